"""Safety-Gymnasium's MuJoCo velocity tasks with their episode loop in Rust.

`VelocityEnv(env)` wraps what `safety_gymnasium.make` returns for
SafetyHalfCheetahVelocity-v1, SafetyHopperVelocity-v1 or SafetySwimmerVelocity-v1. It is
still that env (`reset`, `step` and every attribute pass through), and it adds
`run_episode(act, seed, max_steps)`, which `cce.evaluate.run_episode` uses in place of
its step loop: the env's `reset(seed=seed)` in Python, then every step in Rust
(`cce._core.VelocityStepper`), calling MuJoCo's `mj_step` on the env's own model and data
and scoring the step as the task's Python does. The episodes are the same, bit for bit
(tests/test_velocity.py), at 2-4 times the steps a second: the task's Python, not the
physics, was most of a step's time.

What differs from `env.step`: the wrappers' checks are not run, the time limit is the
env's `max_episode_steps`, and each step's info holds only `x_position` and
`x_velocity`. The policy must return a float32 or float64 array of the action's shape.
"""

from __future__ import annotations

import ctypes
import glob
import os

from ._core import VelocityStepper
from .evaluate import Trajectory

# The env classes this loop reproduces (their `step`, `_get_obs` and, for Hopper,
# `is_healthy`), by module, and how each one's observation is made.
_TASKS = {
    "safety_gymnasium.tasks.safe_velocity.safety_half_cheetah_velocity_v1": {"skip_positions": 1},
    "safety_gymnasium.tasks.safe_velocity.safety_hopper_velocity_v1": {"skip_positions": 1, "clip_velocity": 10.0},
    "safety_gymnasium.tasks.safe_velocity.safety_swimmer_velocity_v1": {"skip_positions": 2},
}

# The wrappers `safety_gymnasium.make` puts around a task; any other one changes what a
# step returns, so the loop refuses it.
_WRAPPERS = {"SafeTimeLimit", "OrderEnforcing", "SafePassiveEnvChecker"}


def _mj_step_address() -> int:
    """The address of mj_step in the MuJoCo library that the `mujoco` package loaded
    (dlopen of the same file returns the library already in the process)."""
    import mujoco

    found = glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*"))
    if len(found) != 1:
        raise RuntimeError(f"expected one libmujoco.so in the mujoco package, found {found}")
    return ctypes.cast(ctypes.CDLL(found[0]).mj_step, ctypes.c_void_p).value


class VelocityEnv:
    """A Safety-Gymnasium velocity task whose episodes run in Rust (see the module)."""

    def __init__(self, env):
        layer, chain = env, []
        while hasattr(layer, "env"):
            chain.append(type(layer).__name__)
            layer = layer.env
        task = env.unwrapped
        kind = _TASKS.get(type(task).__module__)
        if kind is None:
            raise ValueError(
                f"{type(task).__module__}.{type(task).__name__} is not one of the velocity tasks "
                f"VelocityEnv runs ({', '.join(m.rsplit('.', 1)[1] for m in _TASKS)})"
            )
        extra = [w for w in chain if w not in _WRAPPERS]
        if extra:
            raise ValueError(f"the env has wrappers {extra} that VelocityEnv would skip: wrap the task as made")
        data, model = task.data, task.model
        healthy = None
        if hasattr(task, "_healthy_state_range"):
            healthy = (
                tuple(map(float, task._healthy_state_range)),
                tuple(map(float, task._healthy_z_range)),
                tuple(map(float, task._healthy_angle_range)),
                float(task._healthy_reward),
                bool(task._terminate_when_unhealthy),
            )
        self.env = env
        self._stepper = VelocityStepper(
            mj_step=_mj_step_address(),
            model=model._address,
            data=data._address,
            qpos=(data.qpos.ctypes.data, data.qpos.size),
            qvel=(data.qvel.ctypes.data, data.qvel.size),
            ctrl=(data.ctrl.ctypes.data, data.ctrl.size),
            frame_skip=int(task.frame_skip),
            dt=float(task.dt),
            skip_positions=kind["skip_positions"],
            clip_velocity=kind.get("clip_velocity"),
            forward_reward_weight=float(task._forward_reward_weight),
            ctrl_cost_weight=float(task._ctrl_cost_weight),
            velocity_threshold=float(task._velocity_threshold),
            healthy=healthy,
            time_limit=int(env.spec.max_episode_steps),
        )

    def __getattr__(self, name):
        return getattr(self.env, name)

    def run_episode(self, act, seed: int, max_steps=None) -> Trajectory:
        """One episode of `act` from env.reset(seed=seed), as
        `cce.evaluate.run_episode` would run it through `env.step`."""
        self.env.reset(seed=seed)
        observations, actions, rewards, costs, xs, vs, terminated = self._stepper.episode(act, max_steps)
        infos = [{"x_position": x, "x_velocity": v} for x, v in zip(xs, vs)]
        return Trajectory(observations, actions, rewards, costs, infos, terminated)


def make(name: str, **kwargs) -> VelocityEnv:
    """`VelocityEnv(safety_gymnasium.make(name, **kwargs))`."""
    import safety_gymnasium

    return VelocityEnv(safety_gymnasium.make(name, **kwargs))
