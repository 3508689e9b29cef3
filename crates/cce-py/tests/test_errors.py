"""Bad inputs raise ValueError with the core's message, and leave the optimizer usable."""

import numpy as np
import pytest

import cce


def make(**kw):
    args = dict(bound=1.0, n=10, seed=0)
    args.update(kw)
    return cce.CCE(np.zeros(3), 1.0, **args)


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(rho=2.0), r"rho \(2\) must lie in \(0, 1\)"),
        (dict(rho=0.0), r"rho \(0\) must lie in \(0, 1\)"),
        (dict(alpha=1.5), r"alpha \(1.5\) must lie in \[0, 1\]"),
        (dict(n=0), r"n \(0\) must be at least 1"),
        (dict(bound=[]), "give at least one bound"),
        (dict(bound=float("nan")), "constraint bounds d: NaN is not finite"),
        (dict(covariance="sparse"), "covariance .* must be \"diag\", \"full\", \"cma\" or \"sep_cma\""),
        (dict(weights="best"), "weights .* must be \"objective\", \"uniform\", \"rank\" or \"temperature\""),
        (dict(temperature=0.0), r"temperature \(0\) must be finite and > 0"),
        (dict(temperature=float("nan")), r"temperature \(NaN\) must be finite and > 0"),
        (dict(max_iterations=0), r"max_iterations \(0\) must be positive"),
        (dict(min_std=-1.0), r"min_std \(-1\) must be positive"),
    ],
)
def test_bad_hyperparameters(kw, message):
    with pytest.raises(ValueError, match=message):
        make(**kw)


def test_bad_distributions():
    with pytest.raises(ValueError, match=r"std\[1\] = -1 must be positive"):
        cce.CCE([0.0, 0.0], [1.0, -1.0], bound=1.0)
    with pytest.raises(ValueError, match="std has length 3, expected 2"):
        cce.CCE([0.0, 0.0], [1.0, 1.0, 1.0], bound=1.0)
    with pytest.raises(ValueError, match=r"mean\[0\] = NaN is not finite"):
        cce.CCE([np.nan, 0.0], 1.0, bound=1.0)
    with pytest.raises(ValueError, match="at least one dimension"):
        cce.CCE([], 1.0, bound=1.0)
    with pytest.raises(ValueError, match=r"std\[0\] = 0 must be positive"):
        cce.CCE([0.0], 0.0, bound=1.0, covariance="full")
    with pytest.raises(ValueError, match=r"mean has shape \[2, 2\], expected a 1-D array"):
        cce.CCE(np.zeros((2, 2)), 1.0, bound=1.0)


def test_bad_evaluations():
    opt = make()
    thetas = opt.ask()
    g, h = np.ones(10), np.zeros(10)
    with pytest.raises(ValueError, match="sample 3: objective G = NaN must be finite and > 0"):
        opt.tell(np.where(np.arange(10) == 3, np.nan, 1.0), h)
    with pytest.raises(ValueError, match="sample 0: objective G = 0 must be finite and > 0"):
        opt.tell(np.zeros(10), h)
    with pytest.raises(ValueError, match="sample 1: objective G = -1 must be finite and > 0"):
        opt.tell(np.where(np.arange(10) == 1, -1.0, 1.0), h)
    with pytest.raises(ValueError, match="sample 2: constraint H_0 = NaN is not a number"):
        opt.tell(g, np.where(np.arange(10) == 2, np.nan, 0.0))
    with pytest.raises(ValueError, match="objectives has 9 entries but the population has 10 samples"):
        opt.tell(np.ones(9), np.zeros(9))
    # The case: the objectives are short, and the message says so (not the constraints).
    with pytest.raises(
        ValueError,
        match=r"objectives has 9 entries but the population has 10 samples \(objectives: 9, constraints: 10 rows\)",
    ):
        opt.tell(np.ones(9), np.zeros(10))
    with pytest.raises(ValueError, match="constraints has 11 entries but the population has 10 samples"):
        opt.tell(g, np.zeros(11))
    with pytest.raises(ValueError, match="constraints has 9 entries but the population has 10 samples"):
        opt.tell(g, np.zeros((9, 2)))
    with pytest.raises(ValueError, match="sample 0: number of constraint values: got 2, expected 1"):
        opt.tell(g, np.zeros((10, 2)))
    with pytest.raises(ValueError, match="reported has 2 entries but the population has 10 samples"):
        opt.tell(g, h, reported=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"objectives has shape \[10, 1\], expected a 1-D array"):
        opt.tell(np.ones((10, 1)), h)
    # Nothing was consumed: the same population is still the one to tell.
    assert opt.iteration == 1
    np.testing.assert_array_equal(opt.ask(), thetas)
    opt.tell(g, h)
    assert opt.iteration == 2 and opt.evaluations == 10


@pytest.mark.parametrize("weights", ["uniform", "rank", "temperature"])
def test_other_weights_take_any_finite_objective(weights):
    opt = make(weights=weights)
    h = np.zeros(10)
    with pytest.raises(ValueError, match="sample 4: objective G = inf is not finite"):
        opt.tell(np.where(np.arange(10) == 4, np.inf, -1.0), h)
    with pytest.raises(ValueError, match="sample 0: objective G = NaN is not finite"):
        opt.tell(np.full(10, np.nan), h)
    opt.tell(-np.arange(10.0), h)  # zero and negative objectives are fine
    assert opt.iteration == 2


def test_bad_state():
    opt = make()
    state = opt.state_dict()
    state["optimizer"]["state"]["distribution"]["std"][0] = -1.0
    with pytest.raises(ValueError, match=r"std\[0\] = -1 must be positive"):
        cce.CCE.from_state_dict(state)
    state = opt.state_dict()
    state["config"]["rho"] = 2.0
    with pytest.raises(ValueError, match=r"rho \(2\) must lie in \(0, 1\)"):
        opt.load_state_dict(state)
    with pytest.raises(ValueError, match="invalid state"):
        cce.CCE.from_state_dict({"config": {}})


def test_bad_derive_seed_purpose():
    with pytest.raises(ValueError, match="purpose .* must be"):
        cce.derive_seed(0, "other", 0, 0)
