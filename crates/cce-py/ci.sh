#!/usr/bin/env bash
# CI for the Python bindings: lint the crate, build and install the package into a
# fresh virtualenv (as a user would: pip install ./crates/cce-py[ray]), run pytest.
# Exits non-zero on any failure, including pytest's "no tests collected" (exit 5).
# Env: CCE_PY_VENV (default: a temporary folder), CARGO_TARGET_DIR (default:
# crates/cce-py/target, git-ignored).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/target}"
venv="${CCE_PY_VENV:-$(mktemp -d)/venv}"
start=$SECONDS
phase() { echo "== cce-py [$((SECONDS - start)) s]: $*"; }

phase "cargo fmt, clippy"
for manifest in "$here/Cargo.toml" "$here/examples/golden/Cargo.toml"; do
    cargo fmt --manifest-path "$manifest" --check
    cargo clippy --quiet --manifest-path "$manifest" --all-targets -- -D warnings
done

phase "virtualenv $venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check maturin numpy gymnasium ray pytest

phase "pip install $here[ray]"
# The venv already has maturin: build without an isolated build environment.
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-build-isolation "$here[ray]"

phase "pytest"
cd "$here"
# pytest exits 5 when it collects no test: set -e turns that into a failure too.
"$venv/bin/python" -m pytest -q -p no:cacheprovider tests
# The CEC-2006 definitions against the report's optima (numpy only).
"$venv/bin/python" -m pytest -q -p no:cacheprovider "$here/../../bench/cec2006/test_problems.py"

phase "Safety-Gymnasium benchmark, tiny budget (Python 3.10)"
# safety-gymnasium 1.0 runs on Python 3.10 only: use a 3.10 interpreter if the machine
# has one (on PATH or under pyenv), else say that this step is skipped.
# (A pyenv shim named python3.10 may exist and still fail: try each candidate.)
py310=""
candidates=()
if command -v pyenv >/dev/null; then
    candidates+=("$(pyenv root)"/versions/3.10*/bin/python3.10)
fi
candidates+=("$(command -v python3.10 || true)")
for c in "${candidates[@]}"; do
    if [ -n "$c" ] && [ -x "$c" ] && "$c" -c 'import sys; assert sys.version_info[:2] == (3, 10)' 2>/dev/null; then
        py310="$c"
        break
    fi
done
if [ -n "$py310" ]; then
    venv310="$(dirname "$venv")/venv310"
    "$py310" -m venv "$venv310"
    "$venv310/bin/python" -m pip install --quiet --disable-pip-version-check maturin pytest
    "$venv310/bin/python" -m pip install --quiet --disable-pip-version-check --no-build-isolation "$here[safety]"
    # cce.velocity's Rust loop against env.step, bit for bit (skipped under 3.11 above).
    (cd "$here" && "$venv310/bin/python" -m pytest -q -p no:cacheprovider tests/test_velocity.py)
    out="$(dirname "$venv")/safety-quick"
    bench="$here/../../bench/safety_gymnasium"
    "$venv310/bin/python" "$bench/run.py" --quick --tasks swimmer,hopper --workers 2 --out "$out"
    "$venv310/bin/python" "$bench/run.py" --quick --tasks swimmer --workers 1 --out "$out-1"
    "$venv310/bin/python" "$bench/check.py" "$out" "$out-1"
    # The defaults above are the robust search (five starts, eight checkpoints); a single
    # run that returns its final mean is --stds 0.03 --checkpoints 1.
    "$venv310/bin/python" "$bench/run.py" --quick --tasks hopper --stds 0.03 --checkpoints 1 --workers 2 --out "$out-single"
    "$venv310/bin/python" "$bench/check.py" "$out-single"
    # merge.py rebuilds the same table from the folder (all but its first line, the time),
    # and refuses a folder given twice. (--quick's budget: 16000 steps, 5 x 9000 for the
    # starts and 8 x 2000 for the final choice.)
    "$venv310/bin/python" "$bench/merge.py" --steps 77000 --out "$out-merged" "$out" >/dev/null
    diff <(sed 1d "$out/table.md") <(sed 1d "$out-merged/table.md")
    if "$venv310/bin/python" "$bench/merge.py" --steps 77000 --out "$out-twice" "$out" "$out" 2>/dev/null; then
        echo "merge.py took the same folder twice"; exit 1
    fi
    # certify.py certifies the saved policies again on episodes of their own; the numbers
    # do not depend on the worker count.
    "$venv310/bin/python" "$bench/certify.py" --episodes 6 --workers 2 --out "$out-cert" "$out" >/dev/null
    "$venv310/bin/python" "$bench/certify.py" --episodes 6 --workers 1 --out "$out-cert-1" "$out" >/dev/null
    diff "$out-cert/certified.csv" "$out-cert-1/certified.csv"
    # A second call keeps the rows it already has (and evaluates nothing).
    "$venv310/bin/python" "$bench/certify.py" --episodes 6 --workers 1 --out "$out-cert-1" "$out" | grep -c "kept from" | grep -qx 4
    diff "$out-cert/certified.csv" "$out-cert-1/certified.csv"
    # margin.py re-applies the final choice with a wider margin to a committed log. By hand:
    # Swimmer seed 9's returned checkpoint, cost 22.80 and 24.88 at 2 se, is at
    # 22.80 + 3 x 1.04 = 25.92 at 3 se, over the limit, so it changes; seed 8's (10.15, 13.79) does not.
    log="$bench/results-1e7-four-starts-seeds5-9/swimmer/log.txt"
    "$venv310/bin/python" "$bench/margin.py" --margins 3 "$log" > "$out-margin.txt"
    grep -q "swimmer seed 9: 2 se: mean at 8.34e+06 steps" "$out-margin.txt"
    if grep -q "swimmer seed 8" "$out-margin.txt"; then echo "margin.py changed a choice a wider margin keeps"; exit 1; fi
    # escape.py on a committed folder. Counted by hand in its curves.csv: of the ten wide
    # starts (3 and 4) of Hopper seeds 10-14, five passed a population reward of 1250 within
    # their first 1.5e6 steps (seed 10 both, seed 12 start 4, seed 14 both), two within 1e6.
    "$venv310/bin/python" "$bench/escape.py" "$bench/results-1e7-five-starts-seeds10-14" > "$out-escape.txt"
    grep -q "^| 0.3 | 0/10 | 1/10 | 2/10 | 5/10 |" "$out-escape.txt" || { echo "escape.py miscounts"; exit 1; }
else
    echo "SKIPPED: no Python 3.10 interpreter (safety-gymnasium 1.0 needs 3.10; pyenv install 3.10 to run this step)"
fi

phase "done"
