"""Reference trajectories of ``camp_mujoco/CampNav-v0``: record them, or compare to them.

The fixture ``camp_nav_reference.npz`` next to this file was first recorded with the env as it
was before the radio path was optimised (commit 9e5f83a), and re-recorded for the intended
changes of issue #15: A3 time-to-trigger measured from the first sample where the entering
condition holds (item 19), noise per resource element over the NR subcarrier spacing and the
NR spectral-efficiency cap (item 22); poses, actions and episode ends did not change.
``test_camp_nav_reference.py`` checks that today's env still returns the same numbers.
Regenerate only when a behaviour change is intended::

    python tests/envs/camp_nav_reference.py          # rewrites camp_nav_reference.npz

Trajectories (all with ``observe_heading=True, observe_radio=True`` so the observation
carries every optional entry), per scenario ``thesis`` and ``three_cell``:

- ``random_s0``, ``random_s1``: ``reset(seed=s)`` then 300 uniformly random actions
  (``default_rng(s)``), ``reset()`` at episode end;
- ``goal``: 150 epsilon-greedy actions toward the goal (80 % the compass heading nearest
  the goal direction), every episode started (``options["start"]``) at a free cell centre
  within 4 m of the goal: many goal arrivals, cut paths and collisions;
- ``handover``: 150 uniformly random actions, every episode started at a free cell
  centre of the A3 handover band: many handovers, time-to-trigger timers running across
  decisions.

The last two draw starts, yaws and actions from ``default_rng(5)`` / ``default_rng(6)``.

Every event (a reset or a step) is one row: the observation, the reward / terminated /
truncated of a step (NaN / False on a reset) and their Python types, every ``info`` entry
and its type; the per-step path
arrays ``path_serving_rsrp_dbm`` and ``path_dt_s`` are concatenated with their lengths.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np

import camp_mujoco  # noqa: F401  (registers the envs)

FIXTURE = Path(__file__).with_name("camp_nav_reference.npz")
ENV_ID = "camp_mujoco/CampNav-v0"
SCENARIOS = ("thesis", "three_cell")
N_DECISIONS = 300
ENV_KWARGS = {"observe_heading": True, "observe_radio": True}

SCALAR_KEYS = ("serving_cell", "serving_rsrp_dbm", "handover", "handovers", "handover_count",
               "sinr_db", "throughput_mbps", "distance_m", "goal_distance_m", "collided",
               "is_success", "time_s", "reward_delay", "reward_signal", "reward_handover")
PATH_KEYS = ("path_serving_rsrp_dbm", "path_dt_s")
STEP_ONLY_KEYS = ("reward_delay", "reward_signal", "reward_handover", *PATH_KEYS)


def _policy(name: str, env, rng: np.random.Generator) -> int:
    if name != "goal" or rng.random() < 0.2:
        return int(rng.integers(8))
    x, y, _ = env.unwrapped.backend.pose
    goal = env.unwrapped.layout.goal
    return int(round(math.atan2(goal.y - y, goal.x - x) / (math.pi / 4))) % 8


def trajectories():
    """(scenario, trajectory name, reset seed) of every recorded trajectory."""
    for scenario in SCENARIOS:
        for name, seed in (("random_s0", 0), ("random_s1", 1), ("goal", 5), ("handover", 6)):
            yield scenario, name, seed


def _start_cells(name: str, env) -> np.ndarray | None:
    """(N, 2) candidate start positions [m] of a trajectory, or None (random starts)."""
    if name.startswith("random"):
        return None
    u = env.unwrapped
    centres = u.layout.cell_centers().reshape(-1, 2)
    if name == "goal":
        goal = u.layout.goal
        keep = np.hypot(centres[:, 0] - goal.x, centres[:, 1] - goal.y) < 4.0
    else:
        keep = u.radio_map.handover_region.reshape(-1)
    centres = centres[keep]
    return centres[~u.layout.in_collision(centres)]


def _reset(env, rng, starts, seed=None):
    if starts is None:
        return env.reset(seed=seed)
    x, y = starts[rng.integers(len(starts))]
    yaw = rng.uniform(-math.pi, math.pi)
    return env.reset(seed=seed, options={"start": (float(x), float(y), float(yaw))})


def record(scenario: str, name: str, seed: int) -> dict[str, np.ndarray]:
    """Run one trajectory on the current env; returns its event table (see module doc)."""
    env = gym.make(ENV_ID, scenario=scenario, **ENV_KWARGS)
    rng = np.random.default_rng(seed)
    starts = _start_cells(name, env)
    rows: list[tuple] = []
    obs, info = _reset(env, rng, starts, seed)
    rows.append((obs, math.nan, False, False, info))
    for _ in range(N_DECISIONS if starts is None else N_DECISIONS // 2):
        obs, reward, terminated, truncated, info = env.step(_policy(name, env, rng))
        rows.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = _reset(env, rng, starts)
            rows.append((obs, math.nan, False, False, info))
    env.close()
    return _table(rows)


def _type(value) -> str:
    """Type name, with the dtype and dimension count of an array."""
    if isinstance(value, np.ndarray):
        return f"ndarray[{value.dtype},{value.ndim}]"
    return type(value).__name__


def _unpadded(info: dict) -> dict:
    """The info as recorded: since the fixed-shape info the per-path arrays are padded to
    a fixed length with their valid count in ``path_samples``; the fixture holds the valid
    samples only and predates that key."""
    if "path_samples" not in info:
        return info
    info = dict(info)
    k = info.pop("path_samples")
    rsrp, dt = info["path_serving_rsrp_dbm"], info["path_dt_s"]
    assert np.all(rsrp[k:] == rsrp[k - 1]), "the padding repeats the last sample"
    assert np.all(dt[k:] == 0.0), "the padding stands for no time"
    for key in PATH_KEYS:
        info[key] = info[key][:k]
    return info


def _table(rows: list[tuple]) -> dict[str, np.ndarray]:
    infos = [_unpadded(r[4]) for r in rows]
    out = {
        "obs": np.array([r[0] for r in rows]),
        "reward": np.array([r[1] for r in rows], dtype=float),
        "terminated": np.array([r[2] for r in rows]),
        "truncated": np.array([r[3] for r in rows]),
        "is_step": np.array(["reward_delay" in i for i in infos]),
        "step_types": np.array(["|".join(_type(v) for v in r[:4]) for r in rows]),
        "rsrp_dbm": np.array([i["rsrp_dbm"] for i in infos]),
        "pose": np.array([i["pose"] for i in infos], dtype=float),
        "serving_cell_name": np.array([i["serving_cell_name"] for i in infos]),
        "info_keys": np.array(["|".join(sorted(i)) for i in infos]),
        "info_types": np.array(["|".join(f"{k}:{_type(i[k])}" for k in sorted(i))
                                for i in infos]),
    }
    for key in SCALAR_KEYS:
        out[key] = np.array([i.get(key, math.nan) for i in infos], dtype=float)
    for key in PATH_KEYS:
        parts = [np.asarray(i.get(key, np.empty(0)), dtype=float) for i in infos]
        out[key] = np.concatenate(parts)
        out[key + "_len"] = np.array([len(p) for p in parts])
    return out


def main() -> None:
    arrays = {}
    for scenario, name, seed in trajectories():
        for field, value in record(scenario, name, seed).items():
            arrays[f"{scenario}/{name}/{field}"] = value
    np.savez_compressed(FIXTURE, **arrays)
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
