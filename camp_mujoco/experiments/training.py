"""Train a hybrid Q-learning agent on CampNav: one loop, readable top to bottom.

``train(config, out_dir)`` does, in order:

1. seeding: the agent (and its quantizer) from ``training.seed``; training episode ``e``
   resets the env with ``episode_seed(training.seed, e)``, so a resumed run needs no env
   RNG state; the evaluation starts from ``(training.eval_starts, training.eval_seed)``;
2. env and agent from the config (or, when resuming, the agent from ``checkpoint.npz``);
3. the loop: per episode ``act -> env.step -> observe`` until the episode ends, then
   ``end_episode``; every ``eval_every`` episodes a greedy evaluation on the fixed starts
   adds a row to the learning curve (``curve.csv``; `curve_evaluation`: in the native
   vector env, one robot per start, when the env has one, with the same numbers as the
   single env); every ``checkpoint_every`` episodes the agent and the loop state go into
   ``checkpoint.npz``; with ``training.select_starts > 0``, every ``select_every`` episodes
   (and after the last) a greedy evaluation on separate validation starts offers the agent
   to `selection.PolicySelection`, which keeps the best one in ``selected.npz``;
4. the end: ``agent.npz`` (final agent + loop state; the selected agent when selection is
   on, while ``checkpoint.npz`` keeps the last one), ``curve.csv``, ``final_eval.json``
   (per-start metrics and aggregates), ``final_trajectories.npz`` (the final greedy
   rollouts, thinned) and ``config.json`` (resolved configuration).

Every file is written atomically, and nothing is written before the checkpoint to resume
from (if any) has been read and checked against the config: an unreadable checkpoint or a
different config leaves ``out_dir`` as it was. A checkpoint is the agent's own ``.npz``
(loadable with ``HybridQAgent.load``) plus one JSON entry ``training_state`` holding the resolved config,
the next episode, the curve so far and the counters; resuming from it gives exactly the
Q-table, codevectors and curve of an uninterrupted run (wall times aside).

Curve columns (stable names): ``episode`` (training episodes done), ``eval_mean_full_return``
and ``eval_success_rate`` (greedy, fixed starts, full reward), ``K`` (codevectors),
``epsilon``, ``train_mean_return`` (mean training return, env reward, over the episodes
since the previous row), ``train_decisions`` (total), ``train_wall_s`` (time in training
episodes), ``wall_s`` (total, including evaluations), ``decisions_per_s``
(``train_decisions / train_wall_s``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from camp_mujoco.agents import CheckpointError, HybridQAgent
from camp_mujoco.agents.checkpoint import json_array, load_npz, read_json
from camp_mujoco.experiments.config import TRAINING_DEFAULTS, ConfigError, RunConfig
from camp_mujoco.experiments.evaluation import (TRAJECTORIES, evaluate, evaluate_vector,
                                                evaluation_starts, save_trajectories, summarize)
from camp_mujoco.experiments.explore_starts import StartArchive
from camp_mujoco.experiments.selection import SELECTED, PolicySelection
from camp_mujoco.files.atomic import atomic_path, atomic_write_text, remove_stale_temporaries

__all__ = ["train", "train_episode", "greedy_policy", "greedy_rows", "curve_evaluation",
           "episode_seed", "make_env", "vector_env_obstacle", "open_vector_env",
           "load_checkpoint", "VECTOR_ENV_ID", "SENSING_KWARGS",
           "save_checkpoint", "check_scenario", "check_training_state",
           "check_agent_fits_env", "curve_row", "open_training_checkpoint",
           "check_same_config", "write_curve", "write_json", "write_final_outputs",
           "CURVE_FIELDS", "CHECKPOINT", "FINAL_AGENT"]

#: The one env id with a native vector env (`camp_mujoco.envs.camp_nav_vector`).
VECTOR_ENV_ID = "camp_mujoco/CampNav-v0"
#: env.kwargs of the single env that the vector env lacks (local sensing: lidar, masks).
SENSING_KWARGS = ("observe_scan", "lidar", "action_mask", "mask_margin", "empty_mask")
CHECKPOINT = "checkpoint.npz"
FINAL_AGENT = "agent.npz"
#: Every file a run writes into its directory.
ARTEFACTS = (CHECKPOINT, FINAL_AGENT, "curve.csv", "config.json", "final_eval.json",
             TRAJECTORIES, SELECTED)
CURVE_FIELDS = ("episode", "eval_mean_full_return", "eval_success_rate", "K", "epsilon",
                "train_mean_return", "train_decisions", "train_wall_s", "wall_s",
                "decisions_per_s")
_STATE_FORMAT = "camp_mujoco.experiments.training/1"
#: Config fields that may differ between a checkpoint and the run that resumes it (the
#: scenario may be named differently: its content hash is checked instead).
_RESUMABLE_CHANGES = {("training", "episodes"), ("training", "checkpoint_every"),
                      ("env", "scenario")}


def episode_seed(seed: int, episode: int) -> int:
    """The env reset seed of training episode ``episode`` of a run seeded ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(episode)]).generate_state(1)[0])


def make_env(config: RunConfig, env_id: str | None = None):
    """The configured CampNav env (``gymnasium.make``, with the 1000-decision time limit)."""
    return gym.make(env_id or config.env.id, **config.env.make_kwargs())


def vector_env_obstacle(config: RunConfig) -> tuple[str, object, str] | None:
    """The first env field of ``config`` that keeps it from the native vector env, as
    (field, value, why); None when the configured env has one (`VECTOR_ENV_ID`, no local
    sensing in ``env.kwargs``)."""
    if config.env.id != VECTOR_ENV_ID:
        return ("env.id", config.env.id,
                f"only {VECTOR_ENV_ID!r} has a native vector env (e.g. not the MuJoCo env)")
    for key in SENSING_KWARGS:
        value = config.env.kwargs.get(key)
        if value not in (None, False):
            return (f"env.kwargs.{key}", value,
                    "the native vector env has no local sensing (lidar scan, action mask)")
    return None


def open_vector_env(config: RunConfig, n_envs: int):
    """The configured env as a native vector env of ``n_envs`` robots (the registry's
    1000-decision limit). Raises ``ConfigError`` naming the field when it has none
    (`vector_env_obstacle`) or when the vector env rejects the env arguments."""
    obstacle = vector_env_obstacle(config)
    if obstacle is not None:
        raise ConfigError(config.source, *obstacle)
    try:
        return gym.make_vec(config.env.id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                            **config.env.make_kwargs())
    except ValueError as exc:
        raise ConfigError(config.source, "env.kwargs", config.env.kwargs,
                          f"the vector env does not take these arguments ({exc})") from None


def _mask(agent, info: dict):
    """The env's action mask when the agent uses masks (``agent.use_action_mask``)."""
    if not getattr(agent, "use_action_mask", False):
        return None
    if "action_mask" not in info:
        raise ConfigError("agent", "agent.use_action_mask", True, "the env reports no action "
                          "mask; make it with env.kwargs.action_mask = true")
    return info["action_mask"]


def greedy_policy(agent, env):
    """The agent's greedy policy obs -> action for ``evaluate``; a masked agent reads the
    env's current mask (``env.action_masks()``)."""
    if not getattr(agent, "use_action_mask", False):
        return agent.greedy_action
    masks = env.unwrapped.action_masks
    return lambda obs: agent.greedy_action(obs, masks())


def greedy_rows(agent):
    """The agent's greedy policy for a batch: observations (m, d) -> actions (m,), each row
    by ``agent.greedy_action`` (so the cell of every row is the single env's, not the
    batched path's matrix-product shortcut; for `evaluation.evaluate_vector`)."""
    return lambda obs: np.array([agent.greedy_action(o) for o in obs], dtype=np.int64)


def _curve_in_vector_env(config: RunConfig, agent) -> bool:
    return vector_env_obstacle(config) is None and not getattr(agent, "use_action_mask", False)


def curve_evaluation(config: RunConfig, agent, starts, eval_env):
    """The learning curve's evaluation: a callable ``() -> list[EpisodeMetrics]`` of the
    agent's greedy policy from ``starts``, as it is when called.

    When the configured env has a native vector env (`vector_env_obstacle`) and the agent
    uses no action masks it runs `evaluation.evaluate_vector` in one of one robot per
    start (made here), with `greedy_rows` as the policy: the
    success, return and every other metric of ``evaluate`` in ``eval_env``, bit for bit
    (tested), except the throughput-based link metrics (NaN), which no curve column reads,
    in about a third of the time. Otherwise ``evaluate`` in ``eval_env``. The run's final
    evaluation (``final_eval.json``, trajectories, link metrics) is always ``evaluate``."""
    if not _curve_in_vector_env(config, agent):
        return lambda: evaluate(greedy_policy(agent, eval_env), eval_env, starts)
    vec_env = open_vector_env(config, len(starts))
    return lambda: evaluate_vector(greedy_rows(agent), vec_env, starts)


def train_episode(agent, env, seed: int, start=None, archive: StartArchive | None = None
                  ) -> tuple[float, int]:
    """One exploring episode from ``env.reset(seed=seed)`` (at pose ``start`` (x, y, yaw)
    when given); returns (return, decisions). ``archive``: counts the start and every
    position the robot ends a decision in without the episode terminating."""
    if start is not None and env.unwrapped.layout.in_collision(np.array([start[:2]]))[0]:
        # a visited position the reset's exact disc test refuses (explore_starts docstring);
        # tested here because a reset that raises leaves gymnasium's env checker broken
        if archive is not None:
            archive.forget(start[0], start[1])
        start = None
    obs, info = env.reset(seed=seed, options=None if start is None else {"start": start})
    if archive is not None:
        archive.add(float(obs[0]), float(obs[1]))
    mask = _mask(agent, info)
    episode_return, decisions = 0.0, 0
    while True:
        action = agent.act(obs, explore=True, mask=mask)
        next_obs, reward, terminated, truncated, info = env.step(action)
        mask = _mask(agent, info)
        agent.observe(obs, action, reward, next_obs, terminated, next_mask=mask)  # truncation bootstraps
        if archive is not None and not terminated:
            archive.add(float(next_obs[0]), float(next_obs[1]))
        obs = next_obs
        episode_return += float(reward)
        decisions += 1
        if terminated or truncated:
            break
    agent.end_episode()
    return episode_return, decisions


def exploring_start(tr, archive: StartArchive | None, seed: int, episode: int = 0):
    """The start (x, y, yaw) of training episode ``episode``, reset with ``seed``: with
    probability ``tr.explore_starts`` one drawn from ``archive``
    (`camp_mujoco.experiments.explore_starts`), else None (the scenario's start region);
    always None from episode ``tr.explore_until`` on when that is > 0. The draws come from
    a generator of ``seed`` alone, so a resumed run draws what an uninterrupted one does."""
    if archive is None or not archive.n_positions or 0 < tr.explore_until <= episode:
        return None
    rng = np.random.default_rng([seed, 0x5747])  # "ST": a stream apart from the env's
    return archive.sample(rng) if rng.random() < tr.explore_starts else None


def _archive_from_state(state: dict, path) -> StartArchive:
    try:
        return StartArchive.from_json(state["start_archive"])
    except (KeyError, ValueError) as exc:
        raise CheckpointError(f"{path}: training_state.start_archive: {exc}") from None


# ----------------------------------------------------------------------------- files
def write_curve(path: Path, rows: list[dict]) -> None:
    """Write the learning-curve rows (`CURVE_FIELDS`) to ``path`` as CSV, atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CURVE_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def write_json(path: Path, obj) -> None:
    """Write ``obj`` as indented JSON to ``path``, atomically."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=True) + "\n")


def save_checkpoint(path: str | os.PathLike, agent: HybridQAgent, state: dict) -> Path:
    """Agent + loop ``state`` in one .npz, written atomically (a crash leaves the old file)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        agent.save(tmp)
        with np.load(tmp, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        arrays["training_state"] = json_array(dict(state, format=_STATE_FORMAT))
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    return path


def load_checkpoint(path: str | os.PathLike) -> tuple[HybridQAgent, dict | None]:
    """(agent, loop state) from a checkpoint; the state is None for a bare ``agent.save``
    file. Any unreadable or inconsistent file raises ``CheckpointError`` naming it."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    agent = HybridQAgent.load(path)
    arrays = load_npz(path)
    if "training_state" not in arrays:
        return agent, None
    state = read_json(arrays, "training_state", path)
    if not isinstance(state, dict) or state.get("format") != _STATE_FORMAT:
        raise CheckpointError(f"{path}: training_state has an unknown format")
    check_training_state(state, path)
    if agent.episodes != state["episode"]:
        raise CheckpointError(f"{path}: agent has {agent.episodes} episodes but the loop state "
                              f"says {state['episode']}")
    return agent, state


def check_training_state(state: dict, path: str | os.PathLike) -> None:
    """Raise ``CheckpointError`` unless a checkpoint's ``training_state`` has the entries
    and types the loop reads: ``config`` a table of tables, ``episode`` an integer >= 0,
    ``curve`` a list of rows, ``counters`` with finite numbers, ``scenario_hash`` (when
    present) a string."""
    for key in ("config", "episode", "curve", "counters"):
        if key not in state:
            raise CheckpointError(f"{path}: training_state has no entry {key!r}")
    config = state["config"]
    if not isinstance(config, dict) or not all(isinstance(v, dict) for v in config.values()):
        raise CheckpointError(f"{path}: training_state.config must be a table of tables, got "
                              f"{type(config).__name__}")
    episode = state["episode"]
    if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
        raise CheckpointError(f"{path}: training_state.episode = {episode!r}: must be an "
                              "integer >= 0")
    if not isinstance(state["curve"], list) or not all(isinstance(r, dict) for r in state["curve"]):
        raise CheckpointError(f"{path}: training_state.curve must be a list of rows")
    counters = state["counters"]
    if not isinstance(counters, dict):
        raise CheckpointError(f"{path}: training_state.counters must be a table")
    for key in ("train_decisions", "train_wall_s", "wall_s"):
        value = counters.get(key)
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value) or value < 0):
            raise CheckpointError(f"{path}: training_state.counters.{key} = {value!r}: must "
                                  "be a finite number >= 0")
    returns = counters.get("returns_since_eval")
    if not isinstance(returns, list) or not all(
            isinstance(r, (int, float)) and not isinstance(r, bool) and math.isfinite(r)
            for r in returns):
        raise CheckpointError(f"{path}: training_state.counters.returns_since_eval must be a "
                              "list of finite numbers")
    if not isinstance(state.get("scenario_hash", ""), str):
        raise CheckpointError(f"{path}: training_state.scenario_hash must be a string")


def check_scenario(state: dict, scenario_hash: str, path: str | os.PathLike) -> None:
    """Raise ``CheckpointError`` unless the training ``state`` of checkpoint ``path`` was
    written on the scenario whose content hash is ``scenario_hash`` (`Scenario.hash`): an
    edited or different hall must not resume or run a policy learnt on another."""
    stored = state.get("scenario_hash")
    name = state.get("config", {}).get("env", {}).get("scenario")
    if stored is None:
        raise CheckpointError(f"{path}: training_state records no scenario hash (written by "
                              "an older version); cannot check that the scenario is "
                              "unchanged: use --no-resume or another --out")
    if stored != scenario_hash:
        raise CheckpointError(f"{path}: trained on scenario {name!r} with other content "
                              f"(hash {str(stored)[:12]}, now {scenario_hash[:12]}): the "
                              "scenario file was edited or is another one")


def check_agent_fits_env(agent: HybridQAgent, state: dict | None, env,
                         path: str | os.PathLike) -> None:
    """Raise ``CheckpointError`` unless the agent of checkpoint ``path`` (with its training
    ``state``, None for a bare agent file) can act in ``env``: the same observation layout
    and bounds (the hall's extent) and, when the state records it, the same scenario
    content. A policy learnt on one hall means nothing on another."""
    have, want = agent.observation_space, env.observation_space
    if have.shape != want.shape:
        raise CheckpointError(f"{path}: agent observes {have.shape}, the env gives {want.shape}")
    if not (np.array_equal(have.low, want.low) and np.array_equal(have.high, want.high)):
        raise CheckpointError(f"{path}: agent was trained on observations in "
                              f"[{have.low.tolist()}, {have.high.tolist()}], this env's are "
                              f"[{want.low.tolist()}, {want.high.tolist()}] (another hall)")
    if state is not None and "scenario_hash" in state:
        check_scenario(state, env.unwrapped.scenario.hash, path)


def _config_changes(old: dict, new: dict) -> list[str]:
    changes = []
    for section in sorted(set(old) | set(new)):
        a, b = old.get(section, {}), new.get(section, {})
        if section == "training":  # a key added since the checkpoint was written: its default
            a = {**TRAINING_DEFAULTS, **a}
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key) and (section, key) not in _RESUMABLE_CHANGES:
                changes.append(f"{section}.{key}: {a.get(key)!r} -> {b.get(key)!r}")
    return changes


def write_final_outputs(out: Path, config: RunConfig, agent, counters: dict, curve: list[dict],
                        summary: dict, starts, metrics, trajectories, extra: dict | None = None) -> dict:
    """The end of a training run, for both loops: ``curve.csv``, the final greedy
    rollouts (``TRAJECTORIES``) and ``final_eval.json`` (run name, env, K, training
    decisions and wall time, ``extra`` entries, the evaluation summary and per-start
    metrics; non-finite floats as null). Returns the final record."""
    write_curve(out / "curve.csv", curve)
    final = {
        "run": config.run_name(), "env_id": config.env.id, "scenario": config.env.scenario,
        "episodes": agent.episodes, "K": int(agent.quantizer.K),
        "train_decisions": int(counters["train_decisions"]),
        "train_wall_s": round(counters["train_wall_s"], 3),
        "decisions_per_s": round(counters["train_decisions"] / max(counters["train_wall_s"], 1e-9), 1),
        **(extra or {}),
        "summary": {k: _json_safe(v) for k, v in summary.items()},
        "per_start": [{"start": list(s), **{k: _json_safe(v) for k, v in m.as_dict().items()}}
                      for s, m in zip(starts, metrics)],
    }
    save_trajectories(out / TRAJECTORIES, starts, trajectories)
    write_json(out / "final_eval.json", final)
    return final


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# ----------------------------------------------------------------------------- the run
def open_training_checkpoint(ckpt: Path, scenario_hash: str):
    """``(agent, training_state)`` of a checkpoint written by ``camp train`` (either loop)
    for this scenario content; a `CheckpointError` names the file otherwise."""
    agent, state = load_checkpoint(ckpt)
    if state is None:
        raise CheckpointError(f"{ckpt}: no training_state; not written by camp train")
    check_scenario(state, scenario_hash, ckpt)
    return agent, state


def check_same_config(state: dict, resolved: dict, ckpt: Path) -> None:
    """A resumed run keeps its config (except the budget keys `_config_changes` allows)."""
    changes = _config_changes(state["config"], resolved)
    if changes:
        raise CheckpointError(f"{ckpt}: was written with a different config "
                              f"({'; '.join(changes)}); use --no-resume or another --out")


def curve_row(episode: int, summary: dict, agent, counters: dict) -> dict:
    """One row of ``curve.csv``: the greedy evaluation after ``episode`` training episodes
    and the training counters so far (returns since the last row, decisions, wall times
    [s], training decisions/s)."""
    return {
        "episode": episode,
        "eval_mean_full_return": summary["mean_full_return"],
        "eval_success_rate": summary["success_rate"],
        "K": int(agent.quantizer.K),
        "epsilon": float(agent.epsilon),
        "train_mean_return": float(np.mean(counters["returns_since_eval"])),
        "train_decisions": int(counters["train_decisions"]),
        "train_wall_s": round(counters["train_wall_s"], 3),
        "wall_s": round(counters["wall_s"], 3),
        "decisions_per_s": round(counters["train_decisions"]
                                 / max(counters["train_wall_s"], 1e-9), 1),
    }


def train(config: RunConfig, out_dir: str | os.PathLike, resume: bool = True,
          progress: bool | None = None, stop_after: int | None = None,
          desc: str | None = None, position: int | None = None) -> dict:
    """Train per ``config`` into ``out_dir``; returns the final evaluation summary.

    ``resume``: continue from ``out_dir/checkpoint.npz`` if it exists (its config must
    match, except ``training.episodes`` and ``training.checkpoint_every``); otherwise start
    afresh. ``progress``: tqdm bar (None: only on a terminal), labelled ``desc`` (default:
    the run name) on line ``position`` (for several bars at once). ``stop_after``: stop
    after this many episodes of this call, leaving a checkpoint and no final artefacts (for
    tests of resumption).
    """
    out = Path(out_dir)
    tr = config.training
    resolved = config.to_dict()

    # -- env, evaluation env, fixed evaluation starts
    env = make_env(config)
    eval_env = make_env(config)
    starts = evaluation_starts(env, tr.eval_starts, tr.eval_seed)
    scenario_hash = env.unwrapped.scenario.hash

    # -- agent: from the checkpoint (same scenario content, same config), or fresh
    ckpt = out / CHECKPOINT
    if resume and ckpt.exists():
        agent, state = open_training_checkpoint(ckpt, scenario_hash)
        if "batched" in state:  # its in-flight episodes live in batched_training
            raise CheckpointError(f"{ckpt}: written by camp train --batched "
                                  f"{state['batched'].get('n_envs')}; resume it with the same "
                                  "--batched, or use --no-resume or another --out")
        check_same_config(state, resolved, ckpt)
        curve = list(state["curve"])
        counters = dict(state["counters"])
        start_episode = int(state["episode"])
        archive = _archive_from_state(state, ckpt) if tr.explore_starts > 0 else None
        selection_state = state.get("selection")
    else:
        agent = config.make_agent(env.observation_space, env.action_space)
        curve, start_episode = [], 0
        counters = {"train_decisions": 0, "train_wall_s": 0.0, "wall_s": 0.0,
                    "returns_since_eval": []}
        archive = StartArchive(tr.explore_cell_m) if tr.explore_starts > 0 else None
        selection_state = None
    selection = None
    if tr.select_starts:  # validation starts: drawn like the evaluation starts, another seed
        validate = curve_evaluation(config, agent,
                                    evaluation_starts(env, tr.select_starts, tr.select_seed),
                                    eval_env)
        selection = PolicySelection.resume(out / SELECTED, validate, selection_state, ckpt)

    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out, ARTEFACTS)  # left by a run killed while writing
    write_json(out / "config.json", {**resolved, "source": config.source,
                                      "overrides": list(config.overrides)})

    def loop_state(episode: int) -> dict:
        state = {"config": resolved, "episode": episode, "curve": curve, "counters": counters,
                 "eval_starts": [list(s) for s in starts], "scenario_hash": scenario_hash}
        if archive is not None:
            state["start_archive"] = archive.to_json()
        if selection is not None:
            state["selection"] = selection.to_json()
        return state

    curve_eval = curve_evaluation(config, agent, starts, eval_env)

    # -- the loop
    t_call = time.perf_counter()
    wall0 = counters["wall_s"]
    end = tr.episodes if stop_after is None else min(tr.episodes, start_episode + stop_after)
    bar = tqdm(range(start_episode, end), initial=start_episode, total=tr.episodes,
               disable=(not progress) if progress is not None else None,
               desc=desc or config.run_name(), unit="ep", dynamic_ncols=True, position=position)
    for episode in bar:
        t0 = time.perf_counter()
        seed = episode_seed(tr.seed, episode)
        ret, decisions = train_episode(agent, env, seed,
                                       exploring_start(tr, archive, seed, episode), archive)
        counters["train_wall_s"] += time.perf_counter() - t0
        counters["train_decisions"] += decisions
        counters["returns_since_eval"].append(ret)
        done = episode + 1

        if tr.eval_every and done % tr.eval_every == 0:
            summary = summarize(curve_eval())
            counters["wall_s"] = wall0 + time.perf_counter() - t_call
            curve.append(curve_row(done, summary, agent, counters))
            counters["returns_since_eval"] = []
            write_curve(out / "curve.csv", curve)
            bar.set_postfix(success=f"{summary['success_rate']:.2f}", K=agent.quantizer.K,
                            ret=f"{summary['mean_full_return']:.0f}")

        if selection is not None and (done % tr.select_every == 0 or done == tr.episodes):
            selection.offer(agent, done)

        if tr.checkpoint_every and done % tr.checkpoint_every == 0 or done == end:
            counters["wall_s"] = wall0 + time.perf_counter() - t_call
            save_checkpoint(ckpt, agent, loop_state(done))
    bar.close()
    if end < tr.episodes:
        return {}

    # -- final artefacts
    if start_episode >= tr.episodes and not ckpt.exists():  # pragma: no cover - defensive
        save_checkpoint(ckpt, agent, loop_state(agent.episodes))
    final_agent, extra = agent, None
    if selection is not None:
        final_agent = selection.selected()
        extra = {"episodes": agent.episodes, "selected_episode": selection.best_episode,
                 "selected_validation_return": selection.best_return,
                 "validation_starts": tr.select_starts, "validation_seed": tr.select_seed}
    metrics, trajectories = evaluate(greedy_policy(final_agent, eval_env), eval_env, starts,
                                     return_trajectories=True)
    summary = summarize(metrics)
    counters["wall_s"] = wall0 + time.perf_counter() - t_call
    save_checkpoint(out / FINAL_AGENT, final_agent, loop_state(final_agent.episodes))
    save_checkpoint(ckpt, agent, loop_state(agent.episodes))
    final = write_final_outputs(out, config, final_agent, counters, curve, summary, starts,
                                metrics, trajectories, extra)
    env.close()
    eval_env.close()
    return final
