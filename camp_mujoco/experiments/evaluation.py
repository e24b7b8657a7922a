"""Evaluate any policy on CampNav from a fixed list of starts.

``evaluation_starts`` draws the starts once from a seed, so every method (Q-ODA, grid
Q-learning, the map-aware planners) is scored on the same poses; ``run_episode`` rolls one
policy (any callable ``obs -> action``) out from one start; ``evaluate`` turns the rollouts
into `EpisodeMetrics` under the full reward, with path efficiency measured against the
network-blind A* length from the start to the goal circle.

Link samples: the env reports the serving RSRP at its radio samples (every 40 ms) but
not the throughput there. ``run_episode`` adds ``path_throughput_mbps`` (S,) to every step
info: the radio samples of the decision's path are re-derived from the per-tick path the
env records (every ``RADIO_STRIDE``-th tick ending at the last, the task model's own
rule), the RSRP of every cell read from the radio map there, the serving cell at each
sample identified as the cell whose RSRP is the reported serving RSRP (checked to 1e-6
dB), and the throughput computed with `radio.link.serving_link` (the env's own definition,
so the last sample equals the info's ``throughput_mbps``). `episode_metrics` turns them
into the link metrics (mean and 5th-percentile throughput, outage, handover interruption).

``evaluate_vector`` scores the same starts in one native vector env (`CampNavVectorEnv`,
one robot per start, robot i bit for bit the single env from start i), for the learning
curve's evaluations during training: the same episode metrics as ``evaluate`` except the
throughput-based link metrics (NaN: the vector env keeps no per-tick path) and without
trajectories, at a fraction of the cost (a failing policy runs every start to the decision
limit, and ten single-env episodes of 1000 decisions dominated such a training run).

``save_trajectories`` / ``load_trajectories`` store the rollouts of an evaluation compactly
(``final_trajectories.npz``: the starts and, per start, the positions thinned to at most
`TRAJECTORY_POINTS` points, float32, first and last point kept), for figures drawn later.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from camp_mujoco.experiments.metrics import EpisodeMetrics, episode_metrics, iqm

__all__ = ["evaluation_starts", "run_episode", "evaluate", "evaluate_vector",
           "shortest_length_m", "summarize", "EPISODE_INFO_KEYS",
           "path_throughput_mbps", "LINK_SUMMARY_FIELDS",
           "save_trajectories", "load_trajectories", "thin_trajectory", "TRAJECTORIES",
           "TRAJECTORY_POINTS"]

#: File name of stored evaluation trajectories (in a run's directory).
TRAJECTORIES = "final_trajectories.npz"
#: At most this many points are stored per trajectory.
TRAJECTORY_POINTS = 2000

Start = tuple[float, float, float]

#: Link-metric keys `summarize` adds (means over episodes of the `EpisodeMetrics` fields).
LINK_SUMMARY_FIELDS = ("mean_throughput_mbps", "mean_p5_throughput_mbps", "mean_outage_s",
                       "mean_handover_interruption_s")
#: The info entries `episode_metrics` reads (all `evaluate_vector` keeps of a step's info).
EPISODE_INFO_KEYS = ("reward_delay", "reward_signal", "reward_handover", "handovers",
                     "distance_m", "time_s", "is_success", "collided",
                     "path_serving_rsrp_dbm", "path_dt_s")
#: Largest |map RSRP - reported serving RSRP| [dB] accepted when identifying the serving cell.
_SERVING_MATCH_DB = 1e-6


def _layout(scenario_or_layout):
    """A Layout from a Layout, a Scenario, an env (wrapped or not), or a scenario name/path."""
    from camp_mujoco.scenario import Scenario, load_scenario
    from camp_mujoco.world.layout import Layout

    obj = scenario_or_layout
    if isinstance(obj, Layout):
        return obj
    if isinstance(obj, Scenario):
        return obj.layout
    unwrapped = getattr(obj, "unwrapped", None)
    if unwrapped is not None and hasattr(unwrapped, "layout"):
        return unwrapped.layout
    return load_scenario(obj).layout


def evaluation_starts(scenario_or_layout, n: int, seed: int) -> list[Start]:
    """``n`` collision-free start poses ``(x [m], y [m], yaw [rad])`` in the start region.

    A pure function of (layout, n, seed): start i draws its position (``Layout.sample_free``)
    and its yaw (uniform in [-pi, pi)) from its own generator, child i of
    ``SeedSequence(seed)``, so the first m of n starts are the m starts of ``(m, seed)``.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    layout = _layout(scenario_or_layout)
    starts = []
    for child in np.random.SeedSequence(int(seed)).spawn(int(n)):
        rng = np.random.default_rng(child)
        x, y = layout.sample_free(rng, 1)[0]
        starts.append((float(x), float(y), float(rng.uniform(-np.pi, np.pi))))
    return starts


def path_throughput_mbps(env, info: dict, path) -> np.ndarray:
    """Serving-cell throughput [Mbit/s] at the radio samples of one decision, shape (S,)
    like the info's ``path_dt_s`` (padded with the last valid sample).

    Args:
        env: the CampNav env (wrapped or not) that took the decision.
        info: the step's info (``path_serving_rsrp_dbm``, ``path_samples``).
        path: (T, 2) per-tick positions of the decision [m] (the env's trail entry).

    Raises ``ValueError`` when the path's samples do not reproduce the reported serving
    RSRP (a path that is not this decision's, or an env that samples differently).
    """
    from camp_mujoco.envs.task_model import RADIO_STRIDE
    from camp_mujoco.radio.link import serving_link

    u = env.unwrapped
    model = u.model
    xy = np.asarray(path, float).reshape(-1, 2)
    samples = xy[(len(xy) - 1) % RADIO_STRIDE::RADIO_STRIDE]
    serving_rsrp = np.asarray(info["path_serving_rsrp_dbm"], float)
    k = int(info["path_samples"])
    if len(samples) != k:
        raise ValueError(f"a path of {len(xy)} ticks has {len(samples)} radio samples, the "
                         f"info reports {k}")
    points = samples if k >= 2 else np.vstack([samples, samples])
    rsrp = np.asarray(u.radio_map.rsrp_along(points.T)[0], float)[:, :k].T  # (k, C)
    gap = np.abs(rsrp - serving_rsrp[:k, None])
    serving = gap.argmin(axis=1)
    if gap[np.arange(k), serving].max() > _SERVING_MATCH_DB:
        raise ValueError("the path's radio samples do not reproduce the reported serving "
                         f"RSRP (worst gap {gap[np.arange(k), serving].max():.3g} dB)")
    _, rate = serving_link(rsrp, serving, model.noise_dbm, model.bandwidth_mhz,
                           model.max_spectral_efficiency)
    out = np.empty(len(serving_rsrp))
    out[:k], out[k:] = rate, rate[-1]
    return out


def _trail_entry(env):
    episode = getattr(env.unwrapped, "_episode", None)
    trail = episode.get("trail") if isinstance(episode, dict) else None
    return trail[-1] if trail and len(trail) > 1 else None


def run_episode(env, policy: Callable, start: Start, max_steps: int | None = None
                ) -> tuple[list[dict], np.ndarray]:
    """Roll ``policy`` (obs -> action) out from ``start`` until termination or truncation.

    Returns the step ``info`` dicts and the trajectory: the (N, 2) robot positions [m] at
    every control tick (the env's trail), or the pose after each decision when the env keeps
    no trail. ``max_steps`` caps the decisions for envs without a time limit. When the env
    keeps a trail and a radio map, each info also gets ``path_throughput_mbps`` (S,) (see
    `path_throughput_mbps`); the env's own info dict is not modified (a copy is stored).
    """
    obs, info = env.reset(options={"start": tuple(start)})
    poses = [info["pose"][:2]]
    infos = []
    link = hasattr(env.unwrapped, "model") and hasattr(env.unwrapped, "radio_map")
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        path = _trail_entry(env) if link else None
        if path is not None and "path_serving_rsrp_dbm" in info:
            info = {**info, "path_throughput_mbps": path_throughput_mbps(env, info, path)}
        infos.append(info)
        poses.append(info["pose"][:2])
        if terminated or truncated or (max_steps is not None and len(infos) >= max_steps):
            break
    episode = getattr(env.unwrapped, "_episode", None)
    trail = episode.get("trail") if isinstance(episode, dict) else None
    if trail:
        trajectory = np.concatenate([np.asarray(t, float).reshape(-1, 2) for t in trail])
    else:
        trajectory = np.asarray(poses, float)
    return infos, trajectory


def shortest_length_m(layout, start: Start) -> float:
    """A* length from ``start`` to the goal circle: ``max(A* to the centre - tolerance, 1e-6)``."""
    from camp_mujoco.planners.astar import shortest_path

    return max(shortest_path(layout, start[:2]).length_m - layout.goal.tolerance, 1e-6)


class _LengthCache:
    """A* lengths per (layout, start); a layout is keyed by its identity (the cache holds a
    reference to it, so the id cannot be reused by another layout)."""

    def __init__(self):
        self._store: dict[tuple, tuple[object, float]] = {}

    def __call__(self, layout, start: Start) -> float:
        key = (id(layout), float(start[0]), float(start[1]))
        hit = self._store.get(key)
        if hit is None or hit[0] is not layout:
            hit = self._store[key] = (layout, shortest_length_m(layout, start))
        return hit[1]


_lengths = _LengthCache()


def evaluate(policy: Callable, env, starts: Sequence[Start], max_steps: int | None = None,
             return_trajectories: bool = False):
    """Metrics of ``policy`` from each start (same order); see `episode_metrics`.

    With ``return_trajectories`` also returns the list of (N, 2) trajectories.
    """
    layout = _layout(env)
    metrics: list[EpisodeMetrics] = []
    trajectories = []
    for start in starts:
        infos, trajectory = run_episode(env, policy, start, max_steps=max_steps)
        metrics.append(episode_metrics(infos, shortest_length_m=_lengths(layout, start)))
        trajectories.append(trajectory)
    return (metrics, trajectories) if return_trajectories else metrics


def evaluate_vector(policy: Callable, env, starts: Sequence[Start]) -> list[EpisodeMetrics]:
    """``evaluate`` from each start (same order) in one native vector env of
    ``len(starts)`` robots, robot i from start i, until every robot's episode has ended.

    Args:
        policy: batched policy: observations (m, d) of the m robots still in their episode
            (in robot order) -> m actions. For equal metrics with ``evaluate`` it must act
            on each row as the single-env policy acts on that observation (e.g. a row-wise
            ``agent.greedy_action``).
        env: a `CampNavVectorEnv` (``gym.make_vec(..., vectorization_mode=
            "vector_entry_point")``) with ``num_envs == len(starts)`` and the decision limit
            of the single env that ``evaluate`` would use.
        starts: (x, y, yaw) poses, as for ``evaluate``.

    Returns the `EpisodeMetrics` of ``evaluate`` for the same policy and starts, equal
    field by field (tested), except the throughput-based link metrics
    (``mean_throughput_mbps``, ``p5_throughput_mbps``, ``outage_time_s``: NaN, the vector
    env reports no per-tick path). No trajectories.
    """
    env = getattr(env, "unwrapped", env)
    n = len(starts)
    if getattr(env, "num_envs", None) != n:
        raise ValueError(f"the vector env has {getattr(env, 'num_envs', None)} robots but "
                         f"there are {n} starts")
    if n == 0:
        return []
    obs, _ = env.reset(options={"start": np.asarray(starts, dtype=float).reshape(n, 3)})
    episodes: list[list[dict]] = [[] for _ in range(n)]
    running = np.ones(n, dtype=bool)
    actions = np.zeros(n, dtype=np.int64)  # robots past their episode's end: ignored
    while running.any():
        rows = np.flatnonzero(running)
        actions[:] = 0
        actions[rows] = np.asarray(policy(obs[rows])).reshape(-1)
        obs, _, terminated, truncated, info = env.step(actions)
        columns = [(key, info[key]) for key in EPISODE_INFO_KEYS]
        for i in rows.tolist():
            episodes[i].append({key: value[i] for key, value in columns})
        running &= ~(terminated | truncated)
    layout = env.layout
    return [episode_metrics(infos, shortest_length_m=_lengths(layout, start))
            for infos, start in zip(episodes, starts)]


def summarize(metrics: Sequence[EpisodeMetrics]) -> dict:
    """Aggregates over episodes: success rate, mean / IQM full return, and means of the
    other metrics (relative path length over successful episodes only), the link metrics
    among them (`LINK_SUMMARY_FIELDS`)."""
    if not metrics:
        raise ValueError("no episodes to summarize")
    ret = np.array([m.full_return for m in metrics])
    rel = np.array([m.relative_path_length for m in metrics if m.success])
    return {
        "episodes": len(metrics),
        "success_rate": float(np.mean([m.success for m in metrics])),
        "collision_rate": float(np.mean([m.collision for m in metrics])),
        "mean_full_return": float(ret.mean()),
        "iqm_full_return": iqm(ret),
        "mean_decisions": float(np.mean([m.decisions for m in metrics])),
        "mean_time_s": float(np.mean([m.time_s for m in metrics])),
        "mean_relative_path_length": float(rel.mean()) if rel.size else float("nan"),
        "mean_rsrp_dbm": float(np.mean([m.mean_rsrp_dbm for m in metrics])),
        "mean_time_below_poor_s": float(np.mean([m.time_below_poor_s for m in metrics])),
        "mean_handovers": float(np.mean([m.handovers for m in metrics])),
        # link metrics (`LINK_SUMMARY_FIELDS`): NaN when the rollouts had no link samples
        "mean_throughput_mbps": float(np.mean([m.mean_throughput_mbps for m in metrics])),
        "mean_p5_throughput_mbps": float(np.mean([m.p5_throughput_mbps for m in metrics])),
        "mean_outage_s": float(np.mean([m.outage_time_s for m in metrics])),
        "mean_handover_interruption_s": float(np.mean([m.handover_interruption_s
                                                       for m in metrics])),
    }


def thin_trajectory(trajectory, max_points: int = TRAJECTORY_POINTS) -> np.ndarray:
    """Every n-th point of an (N, 2) trajectory, n chosen so that at most ``max_points``
    remain; the first and the last point are always kept."""
    xy = np.asarray(trajectory, float).reshape(-1, 2)
    if len(xy) <= max_points:
        return xy
    step = -(-(len(xy) - 1) // (max_points - 1))  # ceil
    idx = np.arange(0, len(xy), step)
    if idx[-1] != len(xy) - 1:
        idx = np.append(idx, len(xy) - 1)
    return xy[idx]


def save_trajectories(path, starts: Sequence[Start], trajectories: Sequence[np.ndarray],
                      max_points: int = TRAJECTORY_POINTS) -> None:
    """Write the evaluation ``starts`` (n, 3) and their trajectories (``traj_<i>``, thinned,
    float32) to ``path`` (.npz, atomically, no pickle)."""
    from camp_mujoco.files.atomic import atomic_path

    if len(starts) != len(trajectories):
        raise ValueError(f"{len(starts)} starts but {len(trajectories)} trajectories")
    arrays = {"starts": np.asarray(starts, float).reshape(-1, 3)}
    for i, trajectory in enumerate(trajectories):
        arrays[f"traj_{i}"] = thin_trajectory(trajectory, max_points).astype(np.float32)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)


def load_trajectories(path) -> tuple[list[Start], list[np.ndarray]]:
    """(starts, trajectories) written by `save_trajectories`. Raises ``ValueError`` naming
    the file when it is unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            starts = [tuple(float(v) for v in row) for row in data["starts"]]
            trajectories = [np.asarray(data[f"traj_{i}"], float) for i in range(len(starts))]
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: unreadable trajectories file ({exc})") from None
    return starts, trajectories
