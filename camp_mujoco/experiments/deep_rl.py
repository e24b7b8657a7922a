"""Deep-RL baselines on CampNav: Stable-Baselines3 DQN and PPO, sb3-contrib MaskablePPO.

Optional extra: ``pip install 'camp-mujoco[sb3]'`` (stable-baselines3, sb3-contrib and a
pinned torch; install the CPU build of that torch first, see the README). One run, read
top to bottom (`run_deep_rl`):

1. seeding: the algorithm (network initialisation, exploration, minibatches) from the
   spec's seed through SB3's ``seed=``; the training env is reset once with that seed and
   then draws its starts from its own generator; torch runs on the CPU with one thread;
2. env: ``camp_mujoco/CampNav-v0`` (kinematic, 1000-decision time limit, full reward)
   with the observation rescaled to [-1, 1] by the fixed affine map of its bounds
   (`ScaledObservation`; no running statistics, so evaluation needs no saved normaliser).
   The observation is the thesis state (x, y), plus the lidar ranges with
   ``deep_rl.observe_scan=true``;
3. model: SB3's defaults for the algorithm (``MlpPolicy``), gamma 0.99, on the CPU;
4. ``learn(total_steps)`` (default 300 000 decisions), then ``model.zip`` in the run's
   work directory;
5. evaluation: greedy (``deterministic=True``) from the same fixed starts as every other
   method (``training.eval_starts`` / ``training.eval_seed``, default 10 / 12345, the
   shipped configs' values), scored with the full reward by
   `camp_mujoco.experiments.evaluation.evaluate`; the trajectories go to
   ``final_trajectories.npz``.

Tracks: ``dqn`` and ``ppo`` are on the **blind** track (no action mask: the thesis task);
``maskable_ppo`` is on the **masked** track (the policy samples only headings allowed by
the env's lidar mask, ``env.action_masks()``, in training and evaluation; the dynamics and
reward are unchanged). `TRACKS` maps a method to its track.

Overrides a spec may carry (``KEY=VALUE``, checked before any run): ``deep_rl.total_steps``
(int >= 1), ``deep_rl.observe_scan`` (true/false), ``training.eval_starts`` (int >= 1),
``training.eval_seed`` (int >= 0).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

__all__ = ["DEEP_RL_METHODS", "TRACKS", "DEFAULT_TOTAL_STEPS", "DeepRLError",
           "deep_rl_options", "ScaledObservation", "make_env", "run_deep_rl", "track_of"]

DEEP_RL_METHODS = ("dqn", "ppo", "maskable_ppo")
TRACKS = {"dqn": "blind", "ppo": "blind", "maskable_ppo": "masked"}
DEFAULT_TOTAL_STEPS = 300_000
MODEL_FILE = "model.zip"
SB3_HINT = "pip install 'camp-mujoco[sb3]'"
_DEFAULTS = {"total_steps": DEFAULT_TOTAL_STEPS, "observe_scan": False, "eval_starts": 10,
             "eval_seed": 12345}


class DeepRLError(ValueError):
    """A deep-RL run specification is invalid, or the optional extra is missing."""


def track_of(label: str) -> str:
    """``"masked"`` for a method that uses the action mask, else ``"blind"``. Labels of
    masked learners are ``maskable_*``, ``masked_*`` or ``*_masked``."""
    if label in TRACKS:
        return TRACKS[label]
    if label.startswith(("maskable_", "masked_")) or label.endswith("_masked"):
        return "masked"
    return "blind"


def deep_rl_options(method: str, overrides) -> dict:
    """The run's options from its overrides (see the module docstring); a
    `DeepRLError` names a bad one."""
    if method not in DEEP_RL_METHODS:
        raise DeepRLError(f"unknown deep-RL method {method!r}; known: {', '.join(DEEP_RL_METHODS)}")
    options = dict(_DEFAULTS)
    keys = {"deep_rl.total_steps": "total_steps", "deep_rl.observe_scan": "observe_scan",
            "training.eval_starts": "eval_starts", "training.eval_seed": "eval_seed"}
    for item in overrides:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in keys:
            raise DeepRLError(f"{method}: unknown override {item!r}; allowed keys: "
                              f"{', '.join(keys)}")
        key = keys[name]
        try:
            parsed = json.loads(value.strip())
        except json.JSONDecodeError:
            raise DeepRLError(f"{method}: bad value in {item!r}") from None
        if key == "observe_scan":
            if not isinstance(parsed, bool):
                raise DeepRLError(f"{method}: {name} must be true or false, got {value!r}")
        else:
            low = 0 if key == "eval_seed" else 1
            if isinstance(parsed, bool) or not isinstance(parsed, int) or parsed < low:
                raise DeepRLError(f"{method}: {name} must be an integer >= {low}, got {value!r}")
        options[key] = parsed
    return options


class ScaledObservation(gym.ObservationWrapper):
    """The observation mapped affinely from its Box bounds to [-1, 1] (float32); passes
    ``action_masks()`` through for sb3-contrib."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        low = env.observation_space.low.astype(np.float64)
        high = env.observation_space.high.astype(np.float64)
        self._centre = 0.5 * (high + low)
        self._half = np.where(high > low, 0.5 * (high - low), 1.0)
        self.observation_space = gym.spaces.Box(-1.0, 1.0, low.shape, np.float32)

    def observation(self, observation):
        return np.clip((observation - self._centre) / self._half, -1.0, 1.0).astype(np.float32)

    def action_masks(self) -> np.ndarray:
        return self.env.unwrapped.action_masks()


def make_env(scenario: str, observe_scan: bool = False) -> gym.Env:
    """The CampNav-v0 env of a run (time limit 1000), observation scaled to [-1, 1]."""

    return ScaledObservation(gym.make("camp_mujoco/CampNav-v0", scenario=scenario,
                                      observe_scan=observe_scan))


def _import_sb3():
    try:
        import torch
        from sb3_contrib import MaskablePPO
        from stable_baselines3 import DQN, PPO
    except ImportError as exc:
        raise DeepRLError(f"the deep-RL baselines need the optional extra ({SB3_HINT}): "
                          f"{exc}") from None
    return torch, {"dqn": DQN, "ppo": PPO, "maskable_ppo": MaskablePPO}


def run_deep_rl(spec, work_dir: str | os.PathLike) -> dict:
    """Train and evaluate one deep-RL spec (`camp_mujoco.experiments.sweep.RunSpec` with
    ``method`` in `DEEP_RL_METHODS`); returns the fields of the sweep's result record:
    ``summary``, ``per_start``, ``K`` (None), ``episodes`` (training episodes),
    ``track``, ``total_steps``, ``train_s`` and ``train_cpu_s`` (this process)."""
    from stable_baselines3.common.monitor import Monitor

    from camp_mujoco.experiments.evaluation import (TRAJECTORIES, evaluate, evaluation_starts,
                                                    save_trajectories, summarize)

    options = deep_rl_options(spec.method, spec.overrides)
    torch, algorithms = _import_sb3()
    torch.set_num_threads(1)
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    masked = TRACKS[spec.method] == "masked"

    # 1-3. seeding, env, model
    env = Monitor(make_env(spec.scenario, options["observe_scan"]))
    env.reset(seed=spec.seed)
    model = algorithms[spec.method]("MlpPolicy", env, seed=spec.seed, gamma=0.99,
                                    device="cpu", verbose=0)
    # 4. training
    wall, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=options["total_steps"])
    train_s, train_cpu_s = time.perf_counter() - wall, time.process_time() - cpu
    model.save(work / MODEL_FILE)
    episodes = len(env.get_episode_rewards())
    env.close()

    # 5. evaluation on the fixed starts, full reward
    eval_env = make_env(spec.scenario, options["observe_scan"])
    starts = evaluation_starts(eval_env, options["eval_starts"], options["eval_seed"])

    def policy(obs):
        kwargs = {"action_masks": eval_env.action_masks()} if masked else {}
        action, _ = model.predict(obs, deterministic=True, **kwargs)
        return int(action)

    metrics, trajectories = evaluate(policy, eval_env, starts, return_trajectories=True)
    eval_env.close()
    save_trajectories(work / TRAJECTORIES, starts, trajectories)
    return {"summary": summarize(metrics),
            "per_start": [{"start": list(s), **m.as_dict()} for s, m in zip(starts, metrics)],
            "K": None, "episodes": episodes, "track": TRACKS[spec.method],
            "total_steps": options["total_steps"], "observe_scan": options["observe_scan"],
            "train_s": train_s, "train_cpu_s": train_cpu_s}
