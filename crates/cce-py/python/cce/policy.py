"""MLP policies over a flat parameter vector, in the layout of cce-rl.

Layout: for each layer, W row-major (out x in), then b. Hidden layers use tanh and so
does the output layer, so outputs lie in [-1, 1]; `to_action` maps them onto a
Gymnasium action space. `hidden=()` gives a linear policy u = tanh(W o + b).

With `normalize=True` the policy sees (o - mean) / std, the running statistics of the
observations met while learning (ARS V2, Mania et al. 2018): a `Normalizer` that the
evaluator updates after each iteration and that is saved with the policy.
"""

from __future__ import annotations

import json
from typing import Callable, Optional, Sequence, Tuple

import numpy as np


def action_map(space) -> Callable:
    """The map u in [-1, 1] -> an action of `space`, with the space's constants
    worked out once (it runs at every step).

    Box with finite bounds: low + (u + 1) / 2 * (high - low), reshaped to the space's
    shape (unbounded coordinates: u itself). Discrete(n): the index of the largest
    output (plus the space's start).
    """
    kind = type(space).__name__
    if kind == "Discrete":
        start = int(space.start)
        return lambda u: start + int(np.argmax(u))
    if kind == "Box":
        low, high = space.low.reshape(-1), space.high.reshape(-1)
        span, shape, dtype = high - low, space.shape, space.dtype
        finite = np.isfinite(low) & np.isfinite(high)
        if finite.all():
            return lambda u: (low + (u + 1.0) / 2.0 * span).reshape(shape).astype(dtype)
        return lambda u: np.where(finite, low + (u + 1.0) / 2.0 * span, u).reshape(shape).astype(dtype)
    raise ValueError(f"action space {space} is not supported: give a policy of your own")


def to_action(space, u: np.ndarray):
    """Map policy outputs u in [-1, 1] onto `space` (see `action_map`)."""
    return action_map(space)(u)


def output_size(space) -> int:
    """How many outputs a policy needs for `space` (Box: its size, Discrete: n)."""
    kind = type(space).__name__
    if kind == "Discrete":
        return int(space.n)
    if kind == "Box":
        return int(np.prod(space.shape))
    raise ValueError(f"action space {space} is not supported: give a policy of your own")


# Below this variance a coordinate is treated as constant: it is centred, not scaled.
_MIN_VARIANCE = 1e-8

# (count, mean, M2) of a batch of observations: M2 is the sum of squared deviations.
Moments = Tuple[int, np.ndarray, np.ndarray]


def moments(observations) -> Moments:
    """The (count, mean, M2) of a (T, k) array of observations."""
    obs = np.asarray(observations, dtype=np.float64).reshape(len(observations), -1)
    mean = obs.mean(axis=0)
    return len(obs), mean, ((obs - mean) ** 2).sum(axis=0)


def merge(a: Moments, b: Moments) -> Moments:
    """The moments of the union of two batches (Chan, Golub & LeVeque's update)."""
    (na, ma, m2a), (nb, mb, m2b) = a, b
    if na == 0:
        return b
    if nb == 0:
        return a
    n = na + nb
    delta = mb - ma
    return n, ma + delta * (nb / n), m2a + m2b + delta**2 * (na * nb / n)


class Normalizer:
    """Running mean and variance of observations of size `size`, and o -> (o - mean) / std.

    Before any observation (or for a coordinate with variance below 1e-8) the std is 1.
    `update(moments)` merges a batch in; the result depends on the order of the
    batches, which the evaluator fixes (sample order), not on the worker count.
    """

    def __init__(self, size: int):
        self.count, self.mean, self.m2 = 0, np.zeros(int(size)), np.zeros(int(size))

    def update(self, batch: Moments) -> None:
        count, mean, m2 = batch
        if np.shape(mean) != self.mean.shape:
            raise ValueError(f"observations have size {np.size(mean)}, expected {self.mean.size}")
        self.count, self.mean, self.m2 = merge((self.count, self.mean, self.m2), (count, mean, m2))

    def std(self) -> np.ndarray:
        var = self.m2 / max(self.count, 1)
        return np.where(var < _MIN_VARIANCE, 1.0, np.sqrt(var))

    def to_dict(self) -> dict:
        return {"count": self.count, "mean": self.mean.tolist(), "m2": self.m2.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Normalizer":
        out = cls(len(d["mean"]))
        out.count, out.mean, out.m2 = int(d["count"]), np.array(d["mean"], float), np.array(d["m2"], float)
        if out.count < 0 or out.m2.shape != out.mean.shape or np.any(out.m2 < 0):
            raise ValueError("a normalizer needs count >= 0 and m2 >= 0 of the mean's size")
        return out


class MlpPolicy:
    """A deterministic MLP u = tanh(W_L ... tanh(W_1 o + b_1) ... + b_L).

    `sizes` = (inputs, hidden..., outputs). With `action_space` the outputs are mapped
    onto it (`to_action`). With `normalize`, o is first replaced by (o - mean) / std of
    `self.normalizer`. `bind(theta)` returns the policy obs -> action for one flat
    parameter vector of length `num_params` (and the normalizer as it is now).
    """

    def __init__(self, sizes: Sequence[int], action_space=None, *, normalize: bool = False):
        if len(sizes) < 2 or any(int(s) < 1 for s in sizes):
            raise ValueError(f"sizes ({list(sizes)}) must be at least (inputs, outputs), each >= 1")
        self.sizes = [int(s) for s in sizes]
        self.action_space = action_space
        self.num_params = sum(o * i + o for i, o in zip(self.sizes[:-1], self.sizes[1:]))
        self.normalizer = Normalizer(self.sizes[0]) if normalize else None

    @classmethod
    def for_env(cls, env, hidden: Sequence[int] = (16,), *, normalize: bool = False) -> "MlpPolicy":
        """An MLP from the env's flattened observation to its action space
        (`hidden=()`: linear)."""
        inputs = int(np.prod(env.observation_space.shape))
        return cls([inputs, *hidden, output_size(env.action_space)], env.action_space, normalize=normalize)

    def layers(self, theta) -> list:
        """The (W, b) of each layer, views into theta."""
        theta = np.asarray(theta, dtype=np.float64)
        if theta.shape != (self.num_params,):
            raise ValueError(f"theta has shape {theta.shape}, expected ({self.num_params},)")
        out, at = [], 0
        for i, o in zip(self.sizes[:-1], self.sizes[1:]):
            w = theta[at : at + o * i].reshape(o, i)
            b = theta[at + o * i : at + o * i + o]
            out.append((w, b))
            at += o * i + o
        return out

    def outputs(self, layers, obs) -> np.ndarray:
        """The outputs u in [-1, 1] for one observation."""
        h = np.asarray(obs, dtype=np.float64).reshape(-1)
        for w, b in layers:
            h = np.tanh(w @ h + b)
        return h

    def bind(self, theta) -> Callable:
        layers = self.layers(theta)
        to_env = (lambda u: u) if self.action_space is None else action_map(self.action_space)
        if self.normalizer is None:
            shift, scale = 0.0, 1.0
        else:
            shift, scale = self.normalizer.mean.copy(), self.normalizer.std()

        def act(obs):
            return to_env(self.outputs(layers, (np.asarray(obs, dtype=np.float64).reshape(-1) - shift) / scale))

        return act

    def save(self, path, theta) -> None:
        """Write the policy (sizes, normalizer) and `theta` as JSON."""
        theta = np.asarray(theta, dtype=np.float64)
        self.layers(theta)  # checks the shape
        data = {"sizes": self.sizes, "theta": theta.tolist()}
        data["normalizer"] = None if self.normalizer is None else self.normalizer.to_dict()
        with open(path, "w") as f:
            json.dump(data, f)

    @classmethod
    def load(cls, path, action_space=None) -> Tuple["MlpPolicy", np.ndarray]:
        """The (policy, theta) that `save` wrote."""
        with open(path) as f:
            data = json.load(f)
        policy = cls(data["sizes"], action_space, normalize=data["normalizer"] is not None)
        if data["normalizer"] is not None:
            policy.normalizer = Normalizer.from_dict(data["normalizer"])
            if policy.normalizer.mean.size != policy.sizes[0]:
                raise ValueError(f"{path}: the normalizer's size is not the policy's {policy.sizes[0]} inputs")
        theta = np.array(data["theta"], dtype=np.float64)
        policy.layers(theta)
        return policy, theta

    def __repr__(self) -> str:
        normalize = "" if self.normalizer is None else ", normalize=True"
        return f"MlpPolicy(sizes={self.sizes}, num_params={self.num_params}{normalize})"


def check_policy(policy, dim: Optional[int]) -> None:
    """A policy must have `bind`; an MLP's parameter count must match D."""
    if not callable(getattr(policy, "bind", None)):
        raise ValueError("policy must have bind(theta) -> (observation -> action)")
    count = getattr(policy, "num_params", None)
    if dim is not None and count is not None and count != dim:
        raise ValueError(f"the policy has {count} parameters but thetas have {dim} columns")
