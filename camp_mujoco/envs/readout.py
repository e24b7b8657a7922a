"""What the CampNav envs show of the task state: the observation (layout, space, values)
and the info entries, for N robots at once. The single env takes row 0 of these arrays, the
vector env all of them, so an observation or info entry is added in one place."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

__all__ = ["observation_structure", "observation_space", "observations", "info_arrays",
           "step_info_arrays", "info_row", "row_info", "INFO_TYPES", "STEP_INFO_TYPES", "RSRP_OBS_RANGE_DBM"]

#: Bounds of the observed serving RSRP [dBm] (measurements are clipped to them).
RSRP_OBS_RANGE_DBM = (-160.0, -30.0)

#: info key -> the Python type of its value in the single env (arrays stay arrays).
INFO_TYPES = {"rsrp_dbm": np.ndarray, "serving_cell": int, "serving_cell_name": str,
              "serving_rsrp_dbm": float, "handover": bool, "handovers": int,
              "handover_count": int, "sinr_db": float, "throughput_mbps": float,
              "distance_m": float, "goal_distance_m": float, "collided": bool,
              "is_success": bool, "time_s": float, "pose": tuple}
#: the entries present after a decision only.
STEP_INFO_TYPES = {"reward_delay": float, "reward_signal": float, "reward_handover": float,
                   "path_serving_rsrp_dbm": np.ndarray, "path_dt_s": np.ndarray,
                   "path_samples": int}


def observation_structure(observe_heading: bool, observe_radio: bool,
                          scan_beams: int = 0) -> dict[str, int]:
    """Name -> index of each observation entry (``x``, ``y``, then ``yaw`` with
    ``observe_heading``, ``serving_rsrp_dbm`` and ``serving_cell`` with ``observe_radio``,
    then ``scan_0`` .. ``scan_<B-1>``, the lidar ranges, with ``scan_beams`` = B > 0; the
    scan entries are always last)."""
    names = ["x", "y"]
    if observe_heading:
        names.append("yaw")
    if observe_radio:
        names += ["serving_rsrp_dbm", "serving_cell"]
    names += [f"scan_{i}" for i in range(scan_beams)]
    return {name: i for i, name in enumerate(names)}


def observation_space(layout, n_cells: int, structure: dict[str, int],
                      scan_range_max: float | None = None) -> spaces.Box:
    """The single-robot ``Box`` (float32) of ``structure`` in hall ``layout``; lidar ranges
    (``scan_<i>``) are bounded by [0, ``scan_range_max``] [m]."""
    bounds = {"x": (0.0, layout.width), "y": (0.0, layout.depth), "yaw": (-math.pi, math.pi),
              "serving_rsrp_dbm": RSRP_OBS_RANGE_DBM, "serving_cell": (0.0, n_cells - 1.0)}
    scan = sum(1 for name in structure if name not in bounds)  # the scan entries
    if scan and scan_range_max is None:
        raise ValueError("observation_space: the structure has lidar ranges; pass "
                         "scan_range_max")
    low, high = zip(*(bounds.get(name, (0.0, scan_range_max)) for name in structure))
    return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)


_STATE_FIELDS = frozenset(("x", "y", "yaw"))


def observations(space: spaces.Box, structure: dict[str, int], state, rsrp: np.ndarray,
                 scan: np.ndarray | None = None) -> np.ndarray:
    """(N, d) float32 observations of a `TaskState` of N robots with every cell's RSRP
    (N, C) [dBm] at them, clipped to ``space``; ``scan`` (N, B) [m] are the lidar ranges
    when ``structure`` has them (its last B entries)."""
    serving = state.serving
    n_scan = len(structure) - structure.get("scan_0", len(structure))  # scan entries are last
    if n_scan and (scan is None or np.shape(scan) != (len(serving), n_scan)):
        raise ValueError(f"observations: the structure has {n_scan} lidar ranges per robot; "
                         f"pass scan of shape ({len(serving)}, {n_scan}), got "
                         f"{None if scan is None else np.shape(scan)}")
    if len(serving) == 1:  # one robot: the same clip on Python floats
        s = serving.item(0)
        values = []
        for name in structure:  # in index order
            if name == "serving_rsrp_dbm":
                values.append(rsrp.item(0, s))
            elif name == "serving_cell":
                values.append(float(s))
            elif name in _STATE_FIELDS:  # x, y, yaw: fields of the state
                values.append(getattr(state, name).item(0))
            else:  # the lidar ranges, the last entries (clipped below, in numpy)
                break
        lo, hi = space.low.tolist(), space.high.tolist()
        for j, v in enumerate(values):
            values[j] = min(max(v, lo[j]), hi[j])
        if not n_scan:
            return np.array([values], dtype=np.float32)
        b = len(values)
        out = np.empty((1, b + n_scan), dtype=np.float32)
        out[0, :b] = values
        out[0, b:] = np.minimum(np.maximum(scan[0], space.low[b:]), space.high[b:])
        return out
    out = np.empty((len(serving), len(structure)))
    for name, j in structure.items():
        if name == "serving_rsrp_dbm":
            out[:, j] = rsrp[np.arange(len(serving)), serving]
        elif name == "serving_cell":
            out[:, j] = serving
        elif name in _STATE_FIELDS:  # x, y, yaw: fields of the state
            out[:, j] = getattr(state, name)
        else:  # the lidar ranges, the last entries
            out[:, j:] = scan
            break
    np.maximum(out, space.low, out=out)  # np.clip's numbers, without its overhead
    np.minimum(out, space.high, out=out)
    return out.astype(np.float32)


def info_arrays(model, state, rsrp: np.ndarray, *, handovers: np.ndarray,
                handover_count: np.ndarray, distance_m: np.ndarray, reached: np.ndarray,
                collided: np.ndarray) -> dict[str, np.ndarray]:
    """The info entries of `INFO_TYPES` as arrays over N robots (``pose`` (N, 3),
    ``rsrp_dbm`` (N, C)): the state, every cell's RSRP (N, C) [dBm] and the episode's
    counters (N,) each."""
    serving = state.serving
    rows = np.arange(len(serving))
    sinr_db, rate = model.link(rsrp, serving)
    return {
        "rsrp_dbm": rsrp.copy(),
        "serving_cell": serving.copy(),
        "serving_cell_name": model.cell_names[serving],
        "serving_rsrp_dbm": rsrp[rows, serving],
        "handover": handovers > 0,
        "handovers": handovers.copy(),
        "handover_count": handover_count.copy(),
        "sinr_db": sinr_db,
        "throughput_mbps": rate,
        "distance_m": distance_m.copy(),
        "goal_distance_m": model.goal_distance(state.x, state.y),
        "collided": collided.copy(),
        "is_success": reached.copy(),
        "time_s": state.time_s.copy(),
        "pose": _columns(state.x, state.y, state.yaw),
    }


def info_row(model, state, rsrp: np.ndarray, *, handovers: int, handover_count: int,
             distance_m: float, reached: bool, collided: bool, out=None) -> dict:
    """The single env's info dict of a `TaskState` of one robot, with a decision's
    `StepOutcome` ``out`` if given: ``row_info`` of `info_arrays` (and
    `step_info_arrays`) built directly from Python scalars, the same keys, values and
    types without numpy's per-call cost (tested against them)."""
    s = state.serving.item(0)
    x, y, yaw = state.x.item(0), state.y.item(0), state.yaw.item(0)
    row = rsrp[0].tolist()
    sinr_db, rate = model.link_at(row, s)
    info = {
        "rsrp_dbm": rsrp[0].copy(),
        "serving_cell": s,
        "serving_cell_name": model.cell_name_list[s],
        "serving_rsrp_dbm": row[s],
        "handover": handovers > 0,
        "handovers": int(handovers),
        "handover_count": int(handover_count),
        "sinr_db": sinr_db,
        "throughput_mbps": rate,
        "distance_m": float(distance_m),
        "goal_distance_m": model.goal_distance_at(x, y),
        "collided": bool(collided),
        "is_success": bool(reached),
        "time_s": state.time_s.item(0),
        "pose": (x, y, yaw),
    }
    if out is not None:  # the outcome's path arrays are its own (a copy would change nothing)
        info.update(reward_delay=out.delay.item(0), reward_signal=out.signal.item(0),
                    reward_handover=out.handover.item(0),
                    path_serving_rsrp_dbm=out.path_serving_rsrp_dbm[0], path_dt_s=out.path_dt_s[0],
                    path_samples=out.path_samples.item(0))
    return info


def _columns(*columns: np.ndarray) -> np.ndarray:
    out = np.empty((len(columns[0]), len(columns)))
    for j, c in enumerate(columns):
        out[:, j] = c
    return out


def step_info_arrays(out) -> dict[str, np.ndarray]:
    """The entries of `STEP_INFO_TYPES` of a `StepOutcome` (arrays over its robots)."""
    return {"reward_delay": out.delay, "reward_signal": out.signal,
            "reward_handover": out.handover, "path_serving_rsrp_dbm": out.path_serving_rsrp_dbm,
            "path_dt_s": out.path_dt_s, "path_samples": out.path_samples}


def row_info(arrays: dict[str, np.ndarray], i: int = 0) -> dict:
    """Robot ``i``'s entries as the single env reports them (Python scalars, a tuple pose,
    array copies)."""
    out = {}
    for key, value in arrays.items():
        kind = _TYPES[key]
        if kind is np.ndarray:
            out[key] = np.array(value[i])
        elif kind is tuple:
            out[key] = tuple(value[i].tolist())
        else:  # tolist gives the Python int / float / bool / str
            out[key] = value[i:i + 1].tolist()[0]
    return out


_TYPES = {**INFO_TYPES, **STEP_INFO_TYPES}
