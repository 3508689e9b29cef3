"""Type stubs of the Rust extension (cce._core)."""

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Floats = npt.ArrayLike

class CCE:
    """The Constrained Cross-Entropy optimizer: maximise G(theta) subject to
    H_j(theta) <= bound[j], with ask/tell on numpy arrays.

    `weights`: "objective" (the paper's G-weighting, needs G > 0), "uniform", "rank" or
    "temperature" (w ∝ exp(G / T) with T = `temperature` times the elites' standard
    deviation of G); all but "objective" take any finite G."""

    def __init__(
        self,
        mean: _Floats,
        std: Union[float, _Floats],
        *,
        bound: Union[float, Sequence[float]],
        rho: float = 0.1,
        n: int = 100,
        beta: float = 0.0,
        alpha: float = 0.5,
        alpha_decay: float = 0.0,
        lambda_: float = 0.0,
        lambda_decay: float = 0.0,
        weights: str = "objective",
        temperature: float = 1.0,
        variance_floor: float = 1e-12,
        archive: int = 4,
        covariance: str = "diag",
        seed: int = 0,
        max_iterations: Optional[int] = None,
        max_evaluations: Optional[int] = None,
        max_trajectories: Optional[int] = None,
        min_std: Optional[float] = None,
        patience: Optional[int] = None,
        lower: Optional[Union[float, _Floats]] = None,
        upper: Optional[Union[float, _Floats]] = None,
    ) -> None: ...
    def ask(self) -> npt.NDArray[np.float64]:
        """The population (n, D) of the current iteration (the same if asked twice)."""
    def tell(
        self,
        objectives: _Floats,
        constraints: _Floats,
        reported: Optional[_Floats] = None,
        trajectories: int = 1,
    ) -> Dict[str, Any]:
        """G (n,), H (n,) or (n, m) for the last ask's rows; returns the report. G must
        be finite, and > 0 with weights="objective"."""
    def stop(self) -> List[Dict[str, Any]]: ...
    @property
    def stop_reasons(self) -> List[Dict[str, Any]]: ...
    @property
    def mean(self) -> npt.NDArray[np.float64]: ...
    @property
    def std(self) -> npt.NDArray[np.float64]: ...
    @property
    def cov(self) -> npt.NDArray[np.float64]: ...
    @property
    def covariance(self) -> str: ...
    @property
    def dim(self) -> int: ...
    @property
    def iteration(self) -> int: ...
    @property
    def evaluations(self) -> int: ...
    @property
    def trajectories(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def bounds(self) -> List[float]: ...
    @property
    def best_feasible(self) -> Optional[Dict[str, Any]]: ...
    @property
    def archive(self) -> List[Dict[str, Any]]:
        """The best feasible samples so far, largest G first (at most `archive`)."""
    @property
    def report(self) -> Optional[Dict[str, Any]]: ...
    def state_dict(self) -> Dict[str, Any]: ...
    def load_state_dict(self, state: Dict[str, Any]) -> None: ...
    @staticmethod
    def from_state_dict(state: Dict[str, Any]) -> "CCE": ...

class Task:
    """A built-in task of cce-rl (docs/nav.md experiments 1-4, docs/lqr.md)."""

    @staticmethod
    def nav(experiment: int, trajectories: int = 10) -> "Task": ...
    @staticmethod
    def lqr(exact: bool = False, trajectories: int = 10) -> "Task": ...
    @property
    def dim(self) -> int: ...
    @property
    def bound(self) -> float: ...
    @property
    def horizon(self) -> int: ...
    @property
    def trajectories(self) -> int: ...
    @property
    def sizes(self) -> Optional[List[int]]: ...
    def evaluate(
        self, thetas: _Floats, seed: int, iteration: int = 1
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], Optional[npt.NDArray[np.float64]], int]:
        """(G, H, reported or None, trajectories per row) for the rows of thetas."""
    def returns(
        self, theta: Sequence[float], seed: int, count: int
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def cost_support(self) -> Optional[Tuple[str, float, float]]: ...
    def certify(
        self, thetas: _Floats, seed: int, trajectories: int = 1000, confidence: float = 0.95
    ) -> Dict[str, Any]:
        """cce-rl's certification against the task's bound, on the same `trajectories`
        start states of `seed` for every row (the dict of `certify`)."""
    def forward(self, theta: Sequence[float], x: Sequence[float]) -> npt.NDArray[np.float64]: ...
    def nav_episode(self, seed: int) -> "NavEpisode": ...
    def lqr_episode(self, seed: int) -> "LqrEpisode": ...

class NavEpisode:
    def observation(self) -> npt.NDArray[np.float64]: ...
    def step(self, action: Sequence[float]) -> Tuple[npt.NDArray[np.float64], float, float, bool]: ...

class LqrEpisode:
    def observation(self) -> npt.NDArray[np.float64]: ...
    def step(self, u: float) -> Tuple[npt.NDArray[np.float64], float, float, bool]: ...
    def j(self) -> float: ...

class VelocityStepper:
    """The episode loop of a Safety-Gymnasium velocity task on an env's MuJoCo model and
    data, given by address (made by cce.velocity.VelocityEnv, which keeps the env alive)."""
    def __init__(
        self,
        *,
        mj_step: int,
        model: int,
        data: int,
        qpos: Tuple[int, int],
        qvel: Tuple[int, int],
        ctrl: Tuple[int, int],
        frame_skip: int,
        dt: float,
        skip_positions: int,
        clip_velocity: Optional[float],
        forward_reward_weight: float,
        ctrl_cost_weight: float,
        velocity_threshold: float,
        healthy: Optional[Tuple[Tuple[float, float], Tuple[float, float], Tuple[float, float], float, bool]],
        time_limit: int,
    ) -> None: ...
    def episode(
        self, act: Any, max_steps: Optional[int] = None
    ) -> Tuple[list, list, List[float], List[float], List[float], List[float], bool]: ...

# The stream indices (`a` of the "user" purpose) of certification episodes, from
# cce-core's stream table: the CLI's certification, and a second one on other episodes.
CERTIFY_STREAM: int
RECERTIFY_STREAM: int

def derive_seed(seed: int, purpose: str, a: int, b: int) -> int:
    """The core's seed for the stream (seed, purpose, a, b); purpose: "sample",
    "evaluation", "mean_evaluation" or "user"."""

def certify(
    candidates: Sequence[Tuple[_Floats, _Floats]],
    bound: float,
    support: Optional[Tuple[str, float, float]],
    confidence: float = 0.95,
) -> Dict[str, Any]:
    """Certify candidates from their per-trajectory (J, Z) on the same trajectories.
    support: ("binary", lo, hi), ("interval", lo, hi) or None (unbounded)."""

def _from_state_dict(state: Dict[str, Any]) -> CCE: ...
