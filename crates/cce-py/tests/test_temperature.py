"""Temperature elite weights (weights="temperature"): negative objectives are fine, and
the update leans towards the better elite by the hand-computed factor."""

import numpy as np
import pytest

import cce


def test_negative_objectives_move_the_mean_towards_the_better_sample():
    # n = 4, rho = 0.5: k = 2 elites; all feasible (H = 0 <= 1), so the elites are the
    # two largest G: samples 1 (G = -1) and 2 (G = -2). Their population std is 1/2,
    # so with temperature = 1, T = 1/2 and w ∝ (exp(-1 / T), exp(-2 / T)), i.e.
    # w = (e^2, 1) / (e^2 + 1). alpha = 1, lambda = 0: the new mean is w . theta.
    opt = cce.CCE(np.zeros(2), 1.0, bound=1.0, n=4, rho=0.5, alpha=1.0, weights="temperature",
                  temperature=1.0, variance_floor=0.0, seed=3)
    thetas = opt.ask()
    report = opt.tell([-3.0, -1.0, -2.0, -4.0], np.zeros(4))
    assert report["k"] == 2 and report["branch"] == "by_objective"
    e2 = np.exp(2.0)
    w1, w2 = e2 / (e2 + 1.0), 1.0 / (e2 + 1.0)
    expected = w1 * thetas[1] + w2 * thetas[2]
    np.testing.assert_allclose(opt.mean, expected, rtol=0, atol=1e-14)
    # Towards the better sample: nearer theta_1 than theta_2 (and than their midpoint).
    assert np.linalg.norm(opt.mean - thetas[1]) < np.linalg.norm(opt.mean - thetas[2])
    # The paper's G-weighting refuses the same objectives.
    paper = cce.CCE(np.zeros(2), 1.0, bound=1.0, n=4, rho=0.5, alpha=1.0, seed=3)
    paper.ask()
    with pytest.raises(ValueError, match="sample 0: objective G = -3 must be finite and > 0"):
        paper.tell([-3.0, -1.0, -2.0, -4.0], np.zeros(4))


def test_temperature_in_optimize_and_state_dict():
    # Maximise -|theta - a|^2 (negative everywhere but at a) under c . theta <= 0.5.
    target, normal = np.array([1.0, 2.0, -1.0]), np.array([1.0, 1.0, 0.0])
    optimum = target - max(0.0, normal @ target - 0.5) * normal / (normal @ normal)

    def fn(theta):
        return -float(np.sum((theta - target) ** 2)), float(normal @ theta)

    result = cce.optimize(fn, np.zeros(3), 2.0, bound=0.5, n=100, seed=1, weights="temperature",
                          temperature=0.5, max_iterations=80)
    np.testing.assert_allclose(result.mean, optimum, atol=0.02)
    state = result.optimizer.state_dict()
    assert state["config"]["weights"] == "temperature" and state["config"]["temperature"] == 0.5
    # A state saved before `temperature` existed still loads (tau = 1).
    del state["config"]["temperature"]
    assert cce.CCE.from_state_dict(state).state_dict()["config"]["temperature"] == 1.0
