"""CCE(lower=, upper=): every sample is clipped onto the box and the update learns from
the clipped points; checked against a known constrained optimum on the box's boundary."""

import json

import numpy as np
import pytest

import cce


@pytest.mark.parametrize("covariance", ["diag", "full", "cma", "sep_cma"])
def test_samples_are_the_unboxed_samples_clipped(covariance):
    lower, upper = np.array([0.0, -1.0, -np.inf]), np.array([1.0, 0.5, 0.0])
    free = cce.CCE(np.zeros(3), 2.0, bound=0.0, n=50, covariance=covariance, weights="rank", seed=3)
    boxed = cce.CCE(np.zeros(3), 2.0, bound=0.0, n=50, covariance=covariance, weights="rank", seed=3,
                    lower=lower, upper=upper)
    raw, clipped = free.ask(), boxed.ask()
    np.testing.assert_array_equal(clipped, np.clip(raw, lower, upper))
    # With mean 0 and std 2, P(x < 0) + P(x > 1) = 0.5 + 0.31: about 40 of 50 samples
    # land on an end of [0, 1] in the first coordinate (binomial sd 2.8).
    assert 30 < np.sum((clipped[:, 0] == 0.0) | (clipped[:, 0] == 1.0)) < 50


def test_an_infinite_box_changes_nothing():
    runs = []
    for box in ({}, {"lower": -np.inf, "upper": np.inf}):
        opt = cce.CCE(np.zeros(2), 1.0, bound=0.0, n=20, weights="rank", seed=1, **box)
        for _ in range(5):
            t = opt.ask()
            opt.tell(-np.sum((t - 3.0) ** 2, axis=1), t[:, 0] - 2.0)
        runs.append(opt.mean)
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("covariance", ["diag", "cma"])
def test_converges_to_the_optimum_on_the_boundary(covariance):
    # max -(x - c)^2 over [0, 1]^3 with c = (2, -1, 0.3), subject to x0 + x2 <= 1.2.
    # x1 = 0 (its bound nearest -1). On x2 = 1.2 - x0 the rest is (x0 - 2)^2 + (0.9 - x0)^2,
    # whose slope 4 x0 - 5.8 < 0 on [0, 1]: x0 = 1 (its bound), x2 = 0.2. Two active
    # bounds and the constraint: x* = (1, 0, 0.2).
    c = np.array([2.0, -1.0, 0.3])
    opt = cce.CCE(np.full(3, 0.5), 0.3, bound=1.2, n=60, rho=0.2 if covariance == "diag" else 0.5,
                  alpha=0.5 if covariance == "diag" else 1.0, weights="rank", covariance=covariance,
                  seed=7, lower=0.0, upper=1.0, variance_floor=1e-30)
    for _ in range(150):
        t = opt.ask()
        assert np.all((t >= 0.0) & (t <= 1.0))
        opt.tell(-np.sum((t - c) ** 2, axis=1), t[:, 0] + t[:, 2])
    best = opt.best_feasible["theta"]
    np.testing.assert_allclose(best, [1.0, 0.0, 0.2], atol=1e-4)
    assert best[0] == 1.0 and best[1] == 0.0  # exactly on the bounds: clipped samples


def test_the_box_survives_a_checkpoint():
    opt = cce.CCE(np.zeros(2), 2.0, bound=0.0, n=20, weights="rank", seed=2, lower=[0.0, -0.5], upper=1.0)
    t = opt.ask()
    opt.tell(-np.sum(t ** 2, axis=1), t[:, 0])
    resumed = cce.CCE.from_state_dict(json.loads(json.dumps(opt.state_dict())))
    np.testing.assert_array_equal(resumed.ask(), opt.ask())
    assert np.all(resumed.ask()[:, 1] >= -0.5)


@pytest.mark.parametrize("box, message", [
    ({"lower": 1.0, "upper": 0.0}, "lower[0] = 1 and upper[0] = 0"),
    ({"lower": [0.0, 2.0], "upper": 1.0}, "lower[1] = 2"),
    ({"lower": [0.0, 0.0, 0.0]}, "lower has 3 entries, the mean 2"),
    ({"upper": [np.nan, 1.0]}, "upper[0] = NaN"),
])
def test_a_bad_box_is_refused(box, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        cce.CCE(np.zeros(2), 1.0, bound=0.0, **box)
