"""One rollout of a policy in a CampNav env, decision by decision, for the recorders.

`make_policy` builds the policy of ``camp video`` / ``camp record`` (a `HybridQAgent`
checkpoint or a planner) together with a matching env; `iter_rollout` steps it and yields
one `RolloutStep` per decision (plus one for the start), while the env still holds that
decision's end state (so a caller can render the MuJoCo camera there).

Per-tick poses: the env keeps the decision's positions at every control tick
(``_episode["trail"]``) but not the headings. `RolloutStep.yaws` reconstructs them: exact at
the decision's start and end (the env's ``info["pose"]``), the direction of motion where the
robot moves (the tracker only drives forward), and linear interpolation (shortest arc)
across the turn-in-place phases (`camp_mujoco.envs.rendering.reconstruct_yaws`, re-exported
here).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from camp_mujoco.envs.rendering import reconstruct_yaws
from camp_mujoco.planners.policy import PLANNERS

__all__ = ["RecordingError", "RolloutStep", "PolicySpec", "make_policy", "iter_rollout",
           "check_output", "reconstruct_yaws", "PLANNERS", "BACKEND_ENV_IDS"]

#: Env id per ``--backend``.
BACKEND_ENV_IDS = {"mujoco": "camp_mujoco/CampNavMujoco-v0", "kinematic": "camp_mujoco/CampNav-v0"}


class RecordingError(ValueError):
    """Bad input to a recorder (output path, extension, policy choice, missing extra)."""


def check_output(path: str | os.PathLike, suffixes: tuple[str, ...], what: str) -> Path:
    """Validate an output path before any expensive work: a known suffix, an existing
    writable directory, not a directory itself. Raises `RecordingError`."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in suffixes:
        raise RecordingError(f"{path}: unknown {what} extension {path.suffix or '(none)'!r}; "
                             f"use one of {', '.join(suffixes)}")
    directory = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise RecordingError(f"{path}: is a directory, not a {what} file name")
    if not directory.is_dir():
        raise RecordingError(f"cannot write {path}: directory {directory} does not exist")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise RecordingError(f"cannot write {path}: directory {directory} is not writable")
    return path


@dataclass
class PolicySpec:
    """What drives the robot: ``policy(obs) -> action`` and how to describe it."""

    policy: Callable
    name: str  # e.g. "astar", "oracle", "checkpoint:runs/x/agent.npz"
    env: object  # the gymnasium env the policy is bound to


def _parse_start(start) -> tuple[float, float, float] | None:
    if start is None:
        return None
    if isinstance(start, str):
        try:
            start = [float(v) for v in start.split(",")]
        except ValueError:
            raise RecordingError(f"--start {start!r}: expected x,y or x,y,yaw (numbers)") from None
    start = tuple(float(v) for v in start)
    if len(start) == 2:
        start = (*start, 0.0)
    if len(start) != 3 or not all(math.isfinite(v) for v in start):
        raise RecordingError(f"start {start!r}: expected x,y or x,y,yaw (finite numbers)")
    return start


def make_policy(*, checkpoint: str | os.PathLike | None = None, planner: str | None = None,
                scenario: str | None = None, backend: str = "mujoco",
                env_kwargs: dict | None = None) -> PolicySpec:
    """Build the env and the policy: exactly one of ``checkpoint`` (a `HybridQAgent` file of
    ``camp train``; its env arguments are reused) or ``planner`` (``"astar"``/``"oracle"``).

    ``scenario`` overrides the checkpoint's scenario (default: the checkpoint's, or
    ``"default"`` for planners); ``backend`` is ``"mujoco"`` or ``"kinematic"``;
    ``env_kwargs`` go to ``gymnasium.make`` (render size, ...). Raises `RecordingError` or
    `CheckpointError` (both ValueErrors) on bad input.
    """
    import gymnasium as gym


    if (checkpoint is None) == (planner is None):
        raise RecordingError("give exactly one of a checkpoint or a planner")
    if backend not in BACKEND_ENV_IDS:
        raise RecordingError(f"backend {backend!r}: use one of {sorted(BACKEND_ENV_IDS)}")
    env_id = BACKEND_ENV_IDS[backend]
    kwargs = dict(env_kwargs or {})
    if checkpoint is not None:
        from camp_mujoco.agents import CheckpointError
        from camp_mujoco.experiments.config import config_from_dict
        from camp_mujoco.experiments.training import check_agent_fits_env, greedy_policy, load_checkpoint

        agent, state = load_checkpoint(checkpoint)
        config = (config_from_dict(state["config"], source=f"{checkpoint} (training_state)")
                  if state is not None else config_from_dict({}, source="defaults"))
        made = config.env.make_kwargs()
        if scenario is not None:
            made["scenario"] = scenario
        env = gym.make(env_id, **{**made, **kwargs})
        try:
            check_agent_fits_env(agent, state, env, checkpoint)
        except CheckpointError:
            env.close()
            raise
        return PolicySpec(greedy_policy(agent, env), f"checkpoint:{checkpoint}", env)

    if planner not in PLANNERS:
        raise RecordingError(f"planner {planner!r}: use one of {', '.join(PLANNERS)}")
    from camp_mujoco.planners.policy import planner_policy

    env = gym.make(env_id, scenario=scenario or "default", **kwargs)
    return PolicySpec(planner_policy(planner, env), planner, env)


@dataclass
class RolloutStep:
    """The start (``index`` 0, ``action`` None) or decision ``index`` >= 1.

    ``positions`` (T, 2) [m], ``times`` (T,) [s] and ``yaws`` (T,) [rad] are the control
    ticks of the decision (for the start: the single start pose); ``pose`` is the exact pose
    at its end, ``info`` the env's info after it (the reset info for the start).
    """

    index: int
    action: int | None
    info: dict
    reward: float
    return_: float
    positions: np.ndarray
    times: np.ndarray
    yaws: np.ndarray
    pose_before: tuple[float, float, float]
    terminated: bool = False
    truncated: bool = False
    extra: dict = field(default_factory=dict)

    @property
    def pose(self) -> tuple[float, float, float]:
        return tuple(self.info["pose"])

    @property
    def time_s(self) -> float:
        return float(self.info["time_s"])


def iter_rollout(env, policy: Callable, *, seed: int | None = None, start=None,
                 max_decisions: int | None = None) -> Iterator[RolloutStep]:
    """Reset ``env`` (``seed``; ``start`` (x, y[, yaw]) or a random start) and run
    ``policy`` until the episode ends or ``max_decisions`` decisions; yields the start, then
    one `RolloutStep` per decision while the env holds that decision's end state."""
    if max_decisions is not None and (isinstance(max_decisions, bool)
                                      or int(max_decisions) != max_decisions
                                      or max_decisions < 1):
        raise RecordingError(f"max_decisions must be an int >= 1, got {max_decisions!r}")
    start = _parse_start(start)
    options = None if start is None else {"start": start}
    obs, info = env.reset(seed=seed, options=options)
    u = env.unwrapped
    tick_dt = 1.0 / float(u.robot_params.control_rate_hz)
    pose = tuple(info["pose"])
    yield RolloutStep(0, None, info, 0.0, 0.0, np.array([pose[:2]], float),
                      np.array([info["time_s"]], float), np.array([pose[2]], float), pose)
    total, index = 0.0, 0
    while max_decisions is None or index < max_decisions:
        index += 1
        action = int(policy(obs))
        t0 = float(info["time_s"])
        before = tuple(info["pose"])
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        positions = np.asarray(u._episode["trail"][-1], float).reshape(-1, 2)
        times = t0 + tick_dt * np.arange(1, len(positions) + 1)
        times[-1] = float(info["time_s"])
        yaws = reconstruct_yaws(positions, before[:2], before[2], info["pose"][2])
        yield RolloutStep(index, action, info, float(reward), total, positions, times, yaws,
                          before, bool(terminated), bool(truncated))
        if terminated or truncated:
            break
