#!/usr/bin/env bash
# The tuning study of docs/tuning.md: one `cce sweep` per nav task (the paper's four and two
# worlds of our own), the same grid for all, 5 seeds at a budget of learning trajectories.
# Usage: bash bench/tuning/sweep.sh OUT BUDGET  (from the repository's root, after cargo build --release)
# Extra `--set` arguments after BUDGET replace the default grid.
set -euo pipefail
out=${1:-results/tuning}
budget=${2:-10000}
shift 2 || true
grid=("$@")
if [ ${#grid[@]} -eq 0 ]; then
  grid=(--set cce.n=20,50,100 --set task.trajectories=1,3,10 --set cce.rho=0.1,0.2
        --set cce.alpha=0.5,0.8 --set init.std=0.3,0.5)
fi
for task in nav-exp1 nav-exp2 nav-exp3 nav-exp4 nav-exp1-feasible nav-world-a nav-world-b; do
  "${CCE:-./target/release/cce}" sweep "$task" "${grid[@]}" --seeds 5 --budget "$budget" --out "$out/$task" -q
  echo "$task: $(head -1 "$out/$task/sweep.md")"
done
