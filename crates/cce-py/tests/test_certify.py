"""Certification: cce.certify against hand-computed bounds and the choice rule, the
optimizer's archive, and certify_run end to end (fresh seeds, worker count, parity
with the Rust Task.certify)."""

import numpy as np
import pytest

import cce
import cce.envs
from helpers import cartpole

K = 50


def binary(ones, k=K):
    """A cost in {0, 1} with `ones` ones among k trajectories."""
    return np.r_[np.ones(ones), np.zeros(k - ones)]


def test_clopper_pearson_matches_the_closed_forms():
    # No "hi" outcome among n draws: P(X <= 0) = (1 - p)^n = delta/m, so the bound is
    # 1 - (delta/m)^(1/n); for m = 3 candidates at 90% confidence, delta/m = 0.1 / 3.
    c = cce.certify([(np.zeros(K), binary(0))] * 3, 0.5, ("binary", 0.0, 1.0), confidence=0.9)
    expected = 1.0 - (0.1 / 3) ** (1.0 / K)
    assert c["method"] == "clopper_pearson" and c["trajectories"] == K
    for candidate in c["candidates"]:
        assert candidate["ucb"] == pytest.approx(expected, abs=1e-12)
        assert candidate["certified"]
    # All but one "hi" outcome: 1 - p^n = delta, p = (1 - delta)^(1/n); on {-1, 0} the
    # bound maps affinely to -1 + p.
    z = -binary(1)  # one -1 (lo), the rest 0 (hi)
    c = cce.certify([(np.zeros(K), z)], 0.0, ("binary", -1.0, 0.0))
    assert c["ucb"] == pytest.approx(-1.0 + 0.95 ** (1.0 / K), abs=1e-12)


def test_empirical_bernstein_matches_its_formula():
    z = np.linspace(0.0, 2.0, 40)
    c = cce.certify([(np.ones(40), z)], 1.5, ("interval", 0.0, 4.0), confidence=0.95)
    log = np.log(2 / 0.05)
    expected = z.mean() + np.sqrt(2 * z.var(ddof=1) * log / 40) + 7 * 4.0 * log / (3 * 39)
    assert c["method"] == "empirical_bernstein"
    assert c["ucb"] == pytest.approx(expected, rel=1e-12)


def test_the_best_certified_beats_a_higher_j_uncertified_candidate():
    high_j = (np.full(K, 5.0), binary(20))  # H = 0.4 > d
    safe = (np.full(K, 3.0), binary(0))  # UCB = 1 - (0.05 / 3)^(1/50) ~ 0.079 <= d
    safer = (np.full(K, 1.0), binary(0))  # certified as well, but lower J
    c = cce.certify([high_j, safe, safer], 0.1, ("binary", 0.0, 1.0))
    assert (c["chosen"], c["certified"]) == (1, True)
    assert [x["certified"] for x in c["candidates"]] == [False, True, True]
    assert c["candidates"][1]["objective"] == {"mean": 3.0, "se": 0.0, "n": K}
    assert c["candidates"][0]["constraint"]["mean"] == pytest.approx(0.4)
    assert c["ucb"] == c["candidates"][1]["ucb"] and c["total_trajectories"] == 3 * K
    assert c["statement"].startswith("certified feasible with 95% confidence: H <= UCB = 0.0")


def test_none_certified_returns_the_least_violating():
    c = cce.certify([(np.full(K, 5.0), binary(25)), (np.full(K, 1.0), binary(15))], 0.1, ("binary", 0.0, 1.0))
    assert (c["chosen"], c["certified"]) == (1, False)
    assert c["ucb"] == min(x["ucb"] for x in c["candidates"]) > 0.1
    assert c["statement"].startswith("NOT certified")
    # No known range: no valid bound, never certified, whatever the numbers.
    c = cce.certify([(np.ones(K), np.zeros(K))], 1.0, None)
    assert (c["certified"], c["method"]) == (False, "none")
    assert c["statement"].startswith("NOT certified") and "no valid bound" in c["statement"]


def test_bad_input_is_a_value_error():
    j = np.zeros(K)
    with pytest.raises(ValueError, match=r"value 0.5 lies outside the cost's support Binary"):
        cce.certify([(j, binary(3) * 0.5)], 0.1, ("binary", 0.0, 1.0))
    with pytest.raises(ValueError, match=r"value 2 lies outside the cost's support Interval"):
        cce.certify([(j, binary(3) * 2.0)], 0.1, ("interval", 0.0, 1.0))
    with pytest.raises(ValueError, match="candidate 1 has 10 trajectories, candidate 0 has 50"):
        cce.certify([(j, binary(0)), (j[:10], binary(0, 10))], 0.1, ("binary", 0.0, 1.0))
    with pytest.raises(ValueError, match="candidate 0 has 50 values of j but 10 of z"):
        cce.certify([(j, binary(0, 10))], 0.1, ("binary", 0.0, 1.0))
    with pytest.raises(ValueError, match="at least one candidate"):
        cce.certify([], 0.1, ("binary", 0.0, 1.0))
    with pytest.raises(ValueError, match=r'support must be \("binary", lo, hi\)'):
        cce.certify([(j, binary(0))], 0.1, ("bernoulli", 0.0, 1.0))
    with pytest.raises(ValueError, match="invalid support"):
        cce.certify([(j, binary(0))], 0.1, ("interval", 1.0, 0.0))
    with pytest.raises(ValueError, match="must lie in"):
        cce.certify([(j, binary(0))], 0.1, None, confidence=1.0)
    with pytest.raises(ValueError, match="candidate 0 must be a pair"):
        cce.certify([(j, j, j)], 0.1, None)


def test_archive_keeps_the_best_feasible_samples():
    # G = exp(-theta^2), H = theta <= 0: feasible samples are the negative ones.
    opt = cce.CCE([0.0], 1.0, bound=0.0, n=20, seed=2, archive=3)
    for _ in range(3):
        thetas = opt.ask()
        opt.tell(np.exp(-thetas[:, 0] ** 2), thetas[:, 0])
    archive = opt.archive
    assert len(archive) == 3 and archive[0]["iteration"] >= 1
    g = [b["evaluation"]["objective"] for b in archive]
    assert g == sorted(g, reverse=True)
    assert all(b["theta"][0] <= 0.0 for b in archive)
    np.testing.assert_array_equal(archive[0]["theta"], opt.best_feasible["theta"])
    resumed = cce.CCE.from_state_dict(opt.state_dict())
    assert [b["iteration"] for b in resumed.archive] == [b["iteration"] for b in archive]
    assert len(cce.CCE([0.0], 1.0, bound=0.0).archive) == 0
    with pytest.raises(ValueError, match="archive"):
        cce.CCE([0.0], 1.0, bound=0.0, archive=0)


@pytest.fixture(scope="module")
def cartpole_run():
    """A tiny CCE run on CartPole with a cost (2 iterations of 12 samples)."""
    policy = cce.MlpPolicy.for_env(cartpole(), hidden=(4,))
    opt = cce.CCE(np.zeros(policy.num_params), 0.5, bound=3.0, n=12, rho=0.25, seed=7, archive=2, max_iterations=2)
    with cce.Evaluator(cartpole, policy, episodes=2, temperature=100.0) as ev:
        while not opt.stop_reasons:
            cce.step(opt, ev)
    assert len(opt.archive) == 2
    return policy, opt


def test_certify_run_on_a_gymnasium_env(cartpole_run):
    policy, opt = cartpole_run
    support = ("interval", 0.0, 500.0)
    by_workers = {}
    for workers in (1, 2):
        with cce.Evaluator(cartpole, policy, episodes=2, temperature=100.0, num_workers=workers) as ev:
            by_workers[workers] = cce.certify_run(opt, ev, trajectories=60, cost_support=support)
            if workers == 1:
                unbounded = cce.certify_run(opt, ev, trajectories=60)  # the support is unknown
    c = by_workers[1]
    assert c["candidates"] == by_workers[2]["candidates"], "the worker count changed the numbers"
    assert (c["trajectories"], c["total_trajectories"], len(c["candidates"])) == (60, 180, 3)
    assert c["candidates"][0]["label"] == "mean" and c["method"] == "empirical_bernstein"
    assert all(x["objective"]["n"] == x["constraint"]["n"] == 60 for x in c["candidates"])
    assert [x["returned"] for x in c["candidates"]] == [i == c["chosen"] for i in range(3)]
    thetas = [opt.mean] + [b["theta"] for b in opt.archive]
    np.testing.assert_array_equal(c["theta"], thetas[c["chosen"]])
    assert c["seed"] == cce.certification_seed(opt.seed)
    assert unbounded["statement"].startswith("NOT certified") and unbounded["method"] == "none"
    lines = cce.format_certificate(c).splitlines()
    assert [line.startswith("-> ") for line in lines[:3]] == [i == c["chosen"] for i in range(3)]
    assert lines[3] == c["statement"]


def test_certification_episodes_are_fresh_and_shared(cartpole_run):
    policy, opt = cartpole_run
    cert_seed = cce.certification_seed(opt.seed)
    with cce.Evaluator(cartpole, policy, episodes=2, num_workers=2) as ev:
        j, z = ev.returns([opt.mean, opt.mean], seed=cert_seed, episodes=120)  # blocks of 50: 3 per row
    assert j.shape == (2, 120) and z.shape == (2, 120, 1)
    np.testing.assert_array_equal(j[0], j[1])  # the same episodes for every candidate
    env, act = cartpole(), policy.bind(opt.mean)
    for k in (0, 77, 119):
        tr = cce.run_episode(env, act, cce.derive_seed(cert_seed, "user", k, 0))
        assert (sum(tr.rewards), sum(tr.costs)) == (j[0, k], z[0, k, 0])
    # No certification episode starts from a seed learning used (2 iterations, 12 samples, 2 episodes).
    learning = {cce.episode_seed(opt.seed, l, i, e) for l in (1, 2) for i in range(12) for e in range(2)}
    assert learning.isdisjoint(cce.derive_seed(cert_seed, "user", k, 0) for k in range(1000))


def test_a_second_stream_gives_other_episodes(cartpole_run):
    """certify_policies(stream=) draws its episodes from certification_seed(seed, stream):
    the same numbers as evaluating those episodes by hand, none shared with the default's."""
    policy, opt = cartpole_run
    support = ("interval", 0.0, 500.0)
    first, second = cce.certification_seed(opt.seed), cce.certification_seed(opt.seed, 0xCE28)
    assert first != second and first == cce.derive_seed(opt.seed, "user", 0xCE27, 0)
    assert second == cce.derive_seed(opt.seed, "user", 0xCE28, 0)
    with cce.Evaluator(cartpole, policy, episodes=2) as ev:
        c = cce.certify_policies(ev, [opt.mean], 3.0, seed=opt.seed, trajectories=30, cost_support=support,
                                 stream=0xCE28)
        j, z = ev.returns([opt.mean], seed=second, episodes=30)
    assert c["seed"] == second
    assert c["candidates"][0]["objective"]["mean"] == pytest.approx(j.mean(), rel=1e-12)
    assert c["candidates"][0]["constraint"]["mean"] == pytest.approx(z.mean(), rel=1e-12)
    starts = lambda s: {cce.derive_seed(s, "user", k, 0) for k in range(1000)}  # noqa: E731
    assert starts(first).isdisjoint(starts(second))


def test_certify_run_on_nav_equals_the_rust_task_certify():
    task = cce.envs.task(1)
    opt = cce.CCE(np.zeros(task.dim), 0.3, bound=task.bound, n=12, seed=4, weights="rank", max_iterations=2)
    ev = cce.envs.TaskEvaluator(1, trajectories=4)
    while not opt.stop_reasons:
        cce.step(opt, ev)
    c = cce.certify_run(opt, ev, trajectories=200, confidence=0.9)  # the task's support: binary
    assert (c["method"], c["trajectories"], len(c["candidates"])) == ("clopper_pearson", 200, 1 + len(opt.archive))
    assert ev.cost_support == ("binary", -1.0, 0.0)
    thetas = np.stack([opt.mean] + [b["theta"] for b in opt.archive])
    rust = task.certify(thetas, cce.certification_seed(opt.seed), trajectories=200, confidence=0.9)
    strip = [{k: v for k, v in x.items() if k not in ("label", "returned")} for x in c["candidates"]]
    assert strip == rust["candidates"] and rust["statement"] == c["statement"]
    _, z = task.returns(thetas[c["chosen"]], cce.certification_seed(opt.seed), 200)
    assert c["candidates"][c["chosen"]]["constraint"]["mean"] == pytest.approx(z.mean())


def test_certify_policies_checks_before_simulating(cartpole_run):
    policy, opt = cartpole_run
    ev = cce.Evaluator(cartpole, policy)
    with pytest.raises(ValueError, match="confidence"):
        cce.certify_policies(ev, [opt.mean], 3.0, seed=0, confidence=95)
    with pytest.raises(ValueError, match="trajectories"):
        cce.certify_policies(ev, [opt.mean], 3.0, seed=0, trajectories=0)
    with pytest.raises(ValueError, match="expected \\(m, D\\)"):
        cce.certify_policies(ev, opt.mean, 3.0, seed=0)
    two = cce.CCE(np.zeros(policy.num_params), 0.5, bound=[1.0, 2.0])
    with pytest.raises(ValueError, match="one constraint"):
        cce.certify_run(two, ev)
