"""Train a hybrid Q-learning agent on N parallel CampNav episodes (the native vector env).

``train_batched(config, out_dir, n_envs)`` is ``training.train`` with the per-decision loop
replaced by a batched one; it writes the same files (``checkpoint.npz``, ``agent.npz``,
``curve.csv``, ``final_eval.json``, ``final_trajectories.npz``, ``config.json``) and returns
the same final record (plus ``n_envs``), so anything that reads a ``camp train`` run reads
this one. In order:

1. seeding: the agent (and its quantizer) from ``training.seed``; the e-th training episode
   started (e = 0, 1, ...) resets its robot with ``episode_seed(training.seed, e)``, the
   seeds of the per-sample loop; the evaluation starts from ``(training.eval_starts,
   training.eval_seed)``;
2. env: ``gym.make_vec(env.id, num_envs=n_envs, vectorization_mode="vector_entry_point")``
   (`CampNavVectorEnv`; robot i is ``CampNav-v0`` with its own seed, bit for bit), only for
   ``camp_mujoco/CampNav-v0`` and without local sensing (the vector env has none);
3. the loop, one vector step per iteration: ``agent.act_batch`` for all robots, ``env.step``,
   ``agent.learn_batch`` on the robots that were in an episode (the Q update and the
   quantizer's mini-batch update, see `HybridQAgent.learn_batch`). Each robot explores and
   learns with the epsilon and alpha of its own episode index, the values that episode has
   in the per-sample loop (`HybridQAgent.schedules`): counting finished episodes instead
   would run the schedules ahead, since short (colliding) episodes finish first; with
   loop splits each robot has its own loop history (``robot=`` of ``learn_batch``). Then
   for every robot whose episode ended (terminated or truncated; truncation bootstraps),
   in robot order: ``agent.end_episode(robot=i)`` (the agent's counters, SVQ / SOM step,
   the robot's loop history) and, while fewer than ``training.episodes`` episodes were
   started, a new episode on that robot (a reset with its episode seed). Robots without an
   episode idle at the end. The run ends when every started episode has ended;
4. after a step in which the count of finished episodes passed a multiple of ``eval_every``:
   a greedy evaluation on the fixed starts (the protocol of ``training.train``,
   `training.curve_evaluation`: the single env's numbers, in a vector env), one curve row whose ``episode`` is the
   finished count at that step (it may exceed the multiple by up to N - 1); likewise a
   checkpoint after ``checkpoint_every``;
5. the end as ``training.train``.

Checkpoints hold the agent (with the robots' loop histories) and, per robot, its episode
index, return so far and the actions of its current episode; resuming resets each robot with its episode seed and replays those
actions (the env is deterministic), so a resumed run gives exactly the Q-table, codebook and
curve of an uninterrupted one with the same N (tested). A different N is another run: the
episodes interleave differently. Decisions count only robots in an episode.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from camp_mujoco.agents import CheckpointError
from camp_mujoco.experiments.config import ConfigError, RunConfig
from camp_mujoco.experiments.evaluation import evaluate, evaluation_starts, summarize
from camp_mujoco.experiments.training import (ARTEFACTS, CHECKPOINT, FINAL_AGENT,
                                              VECTOR_ENV_ID, check_same_config,
                                              curve_evaluation, curve_row, episode_seed,
                                              greedy_policy, make_env, open_vector_env,
                                              open_training_checkpoint, save_checkpoint,
                                              vector_env_obstacle,
                                              write_curve, write_final_outputs, write_json)
from camp_mujoco.files.atomic import remove_stale_temporaries

__all__ = ["train_batched", "make_vector_env", "check_batched_config", "VECTOR_ENV_ID"]

#: agent options without a batched path (`HybridQAgent.check_batchable`), with their "off".
UNBATCHED_AGENT_OPTIONS = {"hold_action": False, "use_action_mask": False, "replay_batch": 0,
                           "n_step": 1, "novelty_bonus": 0.0, "q_average": 0,
                           "target_every": 0}
_IDLE = -1


def check_batched_config(config: RunConfig) -> None:
    """Raise ``ConfigError`` naming the first field of ``config`` that batched training does
    not support: an env without a native vector env (`training.vector_env_obstacle`: the
    MuJoCo env, local sensing for the masked learners) or an agent option without a
    batched path (`UNBATCHED_AGENT_OPTIONS`). Checks the config only; nothing is built."""
    obstacle = vector_env_obstacle(config)
    if obstacle is not None:
        field, value, why = obstacle
        raise ConfigError(config.source, field, value,
                          f"batched training needs the native vector env, and {why}; train "
                          "this config without --batched")
    if config.training.explore_starts > 0:
        raise ConfigError(config.source, "training.explore_starts", config.training.explore_starts,
                          "exploring starts have no batched path; train this config without "
                          "--batched")
    if config.training.select_starts > 0:
        raise ConfigError(config.source, "training.select_starts", config.training.select_starts,
                          "policy selection on validation starts has no batched path; train "
                          "this config without --batched")
    for key, off in UNBATCHED_AGENT_OPTIONS.items():
        value = config.agent.get(key, off)
        if value != off:
            raise ConfigError(config.source, f"agent.{key}", value,
                              "has no batched path (HybridQAgent.act_batch / learn_batch); "
                              "train this config without --batched")


def make_vector_env(config: RunConfig, n_envs: int):
    """The configured env as a native vector env of ``n_envs`` robots (1000-decision limit).
    Raises ``ConfigError`` for a config batched training does not take
    (`check_batched_config`) or env arguments the vector env rejects."""
    check_batched_config(config)
    return open_vector_env(config, n_envs)


def _check_n_envs(n_envs) -> int:
    if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
        raise ConfigError("--batched", "n_envs", n_envs, "must be an integer >= 1")
    return int(n_envs)


class _Robots:
    """Per robot: the index of its current training episode (-1: idle), its return so far
    and the actions of that episode (for checkpoints), kept as one action array per vector
    step since the oldest running episode began."""

    def __init__(self, n: int):
        self.episode = np.full(n, _IDLE, dtype=np.int64)
        self.ret = np.zeros(n)
        self.begin = np.zeros(n, dtype=np.int64)   # vector step at which the episode began
        self.step = 0                               # vector steps so far
        self._history: list[np.ndarray] = []        # actions of steps first_step, first_step + 1, ...
        self._first_step = 0

    def record(self, actions: np.ndarray) -> None:
        """The actions (N,) of one vector step."""
        self._history.append(actions)
        self.step += 1

    def restart(self, rows: np.ndarray) -> None:
        """Robots ``rows`` (bool (N,)) begin a new episode at the next step."""
        self.begin[rows] = self.step
        self.ret[rows] = 0.0
        running = self.episode >= 0
        oldest = int(self.begin[running].min()) if running.any() else self.step
        if oldest - self._first_step > 256:  # forget steps no running episode needs
            del self._history[:oldest - self._first_step]
            self._first_step = oldest

    def recorded(self, step: int) -> np.ndarray:
        """The actions (N,) recorded at vector step ``step`` (still held)."""
        return self._history[step - self._first_step]

    @property
    def actions(self) -> list[list[int]]:
        """Per robot, the actions of its current episode (empty when idle)."""
        return [[] if e < 0 else [int(h[i]) for h in self._history[b - self._first_step:]]
                for i, (e, b) in enumerate(zip(self.episode, self.begin))]

    def to_json(self) -> dict:
        return {"episode": self.episode.tolist(), "return": self.ret.tolist(),
                "actions": self.actions}

    @classmethod
    def from_json(cls, doc, n: int, path) -> "_Robots":
        try:
            robots = cls(n)
            episode = np.asarray(doc["episode"], dtype=np.int64)
            ret = np.asarray(doc["return"], dtype=float)
            actions = [[int(v) for v in a] for a in doc["actions"]]
            if episode.shape != (n,) or ret.shape != (n,) or len(actions) != n \
                    or not np.isfinite(ret).all():
                raise ValueError("shapes do not match n_envs")
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"{path}: training_state.batched.robots is inconsistent "
                                  f"({exc})") from None
        robots.episode, robots.ret = episode, ret
        # the recorded actions as a history ending at step l_max (see _restore)
        l_max = max((len(a) for a in actions), default=0)
        robots.step = robots._first_step = 0
        robots.begin = np.array([l_max - len(a) for a in actions], dtype=np.int64)
        for t in range(l_max):
            robots.record(np.array([a[t - b] if 0 <= t - b < len(a) else 0
                                    for a, b in zip(actions, robots.begin)], dtype=np.int64))
        return robots


def _reset_rows(env, rows: np.ndarray, robots: _Robots, seed: int):
    """Reset robots ``rows`` (bool (N,)) to the start of their episodes; returns obs (N, d)."""
    seeds = [episode_seed(seed, int(e)) if rows[i] and e >= 0 else None
             for i, e in enumerate(robots.episode)]
    obs, _ = env.reset(seed=seeds, options={"reset_mask": rows.copy()})
    return obs


def _restore(env, robots: _Robots, seed: int) -> np.ndarray:
    """Rebuild the robots' episodes of a checkpoint (``_Robots.from_json``: robot i with L_i
    recorded actions began at step L_max - L_i of the history): reset robot i with its
    episode seed at replay step L_max - L_i, then step the history, so that every robot
    reaches its recorded state at step L_max (robots not yet begun step action 0 and are
    reset at their turn). Returns the observations (N, d)."""
    active = robots.episode >= 0
    l_max = robots.step
    begin = np.where(active, robots.begin, -1)
    seeds = [episode_seed(seed, int(e)) if e >= 0 else episode_seed(seed, i)
             for i, e in enumerate(robots.episode)]
    obs, _ = env.reset(seed=seeds)
    for t in range(l_max + 1):
        rows = begin == t
        if t > 0 and rows.any():
            obs = _reset_rows(env, rows, robots, seed)
        if t == l_max:
            break
        obs, _, terminated, truncated, _ = env.step(robots.recorded(t))
        if np.any((terminated | truncated) & active & (begin <= t)):
            raise CheckpointError("replaying the checkpoint's episodes ended one early: the "
                                  "scenario or the env changed since it was written")
    return obs


def train_batched(config: RunConfig, out_dir: str | os.PathLike, n_envs: int,
                  resume: bool = True, progress: bool | None = None,
                  stop_after: int | None = None, desc: str | None = None,
                  position: int | None = None) -> dict:
    """Train per ``config`` on ``n_envs`` parallel episodes into ``out_dir``; returns the
    final evaluation record (that of ``training.train``, plus ``n_envs``).

    ``resume``: continue from ``out_dir/checkpoint.npz`` if it exists (written by this
    function with the same ``n_envs`` and config, except ``training.episodes`` and
    ``training.checkpoint_every``). ``progress``, ``desc``, ``position``: the tqdm bar, as
    in ``train``. ``stop_after``: stop at the first step after which this call has
    finished that many episodes, leaving a checkpoint and no final artefacts (for tests).
    """
    n_envs = _check_n_envs(n_envs)
    out = Path(out_dir)
    tr = config.training
    resolved = config.to_dict()

    env = make_vector_env(config, n_envs)
    eval_env = make_env(config)
    starts = evaluation_starts(eval_env, tr.eval_starts, tr.eval_seed)
    scenario_hash = eval_env.unwrapped.scenario.hash

    ckpt = out / CHECKPOINT
    if resume and ckpt.exists():
        agent, state = open_training_checkpoint(ckpt, scenario_hash)
        batched = state.get("batched")
        if not isinstance(batched, dict):
            raise CheckpointError(f"{ckpt}: written by camp train without --batched; resume it "
                                  "without --batched, or use --no-resume or another --out")
        if batched.get("n_envs") != n_envs:
            raise CheckpointError(f"{ckpt}: written with --batched {batched.get('n_envs')!r}, "
                                  f"now {n_envs}: another N is another run; use --no-resume or "
                                  "another --out")
        check_same_config(state, resolved, ckpt)
        curve, counters = list(state["curve"]), dict(state["counters"])
        next_episode = batched.get("next_episode")
        if isinstance(next_episode, bool) or not isinstance(next_episode, int) \
                or next_episode < agent.episodes:
            raise CheckpointError(f"{ckpt}: training_state.batched.next_episode = "
                                  f"{next_episode!r} is inconsistent")
        robots = _Robots.from_json(batched.get("robots"), n_envs, ckpt)
        if int((robots.episode >= 0).sum()) != next_episode - agent.episodes:
            raise CheckpointError(f"{ckpt}: {next_episode - agent.episodes} episodes in flight "
                                  f"but {int((robots.episode >= 0).sum())} robots in one")
        agent.check_batchable()
        obs = _restore(env, robots, tr.seed)
    else:
        agent = config.make_agent(env.single_observation_space, env.single_action_space)
        agent.check_batchable()
        curve, counters = [], {"train_decisions": 0, "train_wall_s": 0.0, "wall_s": 0.0,
                               "returns_since_eval": []}
        robots = _Robots(n_envs)
        first = min(n_envs, tr.episodes)
        robots.episode[:first] = np.arange(first)
        next_episode = first
        obs, _ = env.reset(seed=[episode_seed(tr.seed, i) for i in range(n_envs)])

    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out, ARTEFACTS)
    write_json(out / "config.json", {**resolved, "source": config.source,
                                      "overrides": list(config.overrides), "n_envs": n_envs})

    def loop_state() -> dict:
        return {"config": resolved, "episode": agent.episodes, "curve": curve,
                "counters": counters, "eval_starts": [list(s) for s in starts],
                "scenario_hash": scenario_hash,
                "batched": {"n_envs": n_envs, "next_episode": next_episode,
                            "robots": robots.to_json()}}

    curve_eval = curve_evaluation(config, agent, starts, eval_env)

    t_call = time.perf_counter()
    wall0 = counters["wall_s"]
    start_finished = agent.episodes
    limit = tr.episodes if stop_after is None else min(tr.episodes, start_finished + stop_after)
    bar = tqdm(total=tr.episodes, initial=start_finished,
               disable=(not progress) if progress is not None else None,
               desc=desc or f"{config.run_name()} x{n_envs}", unit="ep", dynamic_ncols=True,
               position=position)
    stopped = False
    while (robots.episode >= 0).any():
        t0 = time.perf_counter()
        active = robots.episode >= 0
        actions = agent.act_batch(obs, explore=True, episode=np.maximum(robots.episode, 0))
        next_obs, reward, terminated, truncated, _ = env.step(actions)
        rows = np.flatnonzero(active)
        agent.learn_batch(obs[rows], actions[rows], reward[rows], next_obs[rows],
                          terminated[rows], episode=robots.episode[rows],
                          robot=rows)  # truncation bootstraps
        robots.ret[rows] += reward[rows]
        robots.record(actions)
        ended = active & (terminated | truncated)
        before = agent.episodes
        for i in np.flatnonzero(ended).tolist():
            agent.end_episode(robot=i)
            counters["returns_since_eval"].append(float(robots.ret[i]))
            if next_episode < tr.episodes:
                robots.episode[i] = next_episode
                next_episode += 1
            else:
                robots.episode[i] = _IDLE
        if ended.any():
            robots.restart(ended)
        restart = ended & (robots.episode >= 0)
        obs = _reset_rows(env, restart, robots, tr.seed) if restart.any() else next_obs
        counters["train_wall_s"] += time.perf_counter() - t0
        counters["train_decisions"] += int(rows.size)
        done = agent.episodes
        if done == before:
            continue
        bar.update(done - before)

        if tr.eval_every and done // tr.eval_every > before // tr.eval_every:
            summary = summarize(curve_eval())
            counters["wall_s"] = wall0 + time.perf_counter() - t_call
            curve.append(curve_row(done, summary, agent, counters))
            counters["returns_since_eval"] = []
            write_curve(out / "curve.csv", curve)
            bar.set_postfix(success=f"{summary['success_rate']:.2f}", K=agent.quantizer.K,
                            ret=f"{summary['mean_full_return']:.0f}")
        stopped = done >= limit and limit < tr.episodes
        if (tr.checkpoint_every and done // tr.checkpoint_every > before // tr.checkpoint_every) \
                or stopped:
            counters["wall_s"] = wall0 + time.perf_counter() - t_call
            save_checkpoint(ckpt, agent, loop_state())
        if stopped:
            break
    bar.close()
    if stopped:
        env.close()
        eval_env.close()
        return {}

    metrics, trajectories = evaluate(greedy_policy(agent, eval_env), eval_env, starts,
                                     return_trajectories=True)
    summary = summarize(metrics)
    counters["wall_s"] = wall0 + time.perf_counter() - t_call
    save_checkpoint(out / FINAL_AGENT, agent, loop_state())
    save_checkpoint(ckpt, agent, loop_state())
    final = write_final_outputs(out, config, agent, counters, curve, summary, starts, metrics,
                                trajectories, extra={"n_envs": n_envs})
    env.close()
    eval_env.close()
    return final
