"""Calibrate the skid-steer model against MuJoCo and measure the heading step response.

Run ``python benchmarks/calibrate_husky.py`` (it calls `run_calibration` and prints a
Markdown report). Three measurements, all in an empty 40 m x 40 m hall:

1. *Open-loop yaw-rate ratio*: wheel speeds from the inverse kinematics with a given track
   multiplier for a set of ``(v, omega)`` commands (in-place spins and arcs), held 5 s;
   the ratio is the mean gyro yaw rate over the last 2.5 s divided by the commanded rate.
2. *Track multiplier*: fixed-point iteration ``m <- m * mean(omega_cmd / omega_achieved)``
   starting from 1 (ideal diff-drive) until the mean ratio is within 1 % of 1.
3. *Kinematic lags*: first-order lags of (v, omega) for the kinematic backend, by grid
   search on per-decision agreement with MuJoCo (`identify_kinematic_lags`).
4. *Heading step response*: the closed-loop tracker (gyro heading loop) from rest, a
   decision sequence with a 90 degree heading change; overshoot and 2-degree settling time.

Decisions are rest-to-rest (3 s each by default), so the per-decision comparison of step 3
starts both backends at the same pose at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camp_mujoco.robot.params import RobotParams
from camp_mujoco.sim.agreement import empty_hall

__all__ = ["CalibrationResult", "StepResponse", "open_loop_yaw_ratio",
           "calibrate_track_multiplier", "heading_step_response", "run_calibration",
           "identify_kinematic_lags",
           "CALIBRATION_COMMANDS"]

#: (v [m/s], omega [rad/s]) commands used for the yaw-rate ratio
CALIBRATION_COMMANDS = ((0.0, 0.5), (0.0, 1.0), (0.0, 1.5), (0.3, 0.8), (0.5, 0.5), (0.3, -1.2))


def open_loop_yaw_ratio(params: RobotParams, commands=CALIBRATION_COMMANDS,
                        hold_s: float = 5.0) -> np.ndarray:
    """Achieved / commanded yaw rate for each (v, omega) command (open loop, MuJoCo)."""
    from camp_mujoco.sim.mujoco_backend import MujocoBackend

    ratios = []
    with MujocoBackend(empty_hall(), params) as b:
        m, d = b.model, b.data
        n = int(round(hold_s / params.physics_timestep))
        avg_from = n // 2
        import mujoco

        for v, w in commands:
            b.reset(20.0, 20.0, 0.0)
            hb = 0.5 * params.effective_track
            wl = (v - w * hb) / params.wheel_radius
            wr = (v + w * hb) / params.wheel_radius
            d.ctrl[b._act] = (wl, wl, wr, wr)
            acc = 0.0
            for i in range(n):
                mujoco.mj_step(m, d)
                if i >= avg_from:
                    acc += d.sensordata[b._gyro]
            ratios.append(acc / (n - avg_from) / w)
    return np.array(ratios)


def calibrate_track_multiplier(params: RobotParams, tol: float = 0.01, max_iter: int = 8,
                               commands=CALIBRATION_COMMANDS) -> tuple[float, list[dict]]:
    """Fixed-point search of the effective track multiplier; returns (m, history)."""
    m = 1.0
    history = []
    for _ in range(max_iter):
        ratios = open_loop_yaw_ratio(params.replace(track_multiplier=m), commands)
        history.append({"multiplier": m, "ratios": ratios.tolist(),
                        "mean_ratio": float(ratios.mean())})
        if abs(ratios.mean() - 1.0) < tol:
            break
        m *= float(np.mean(1.0 / ratios))
    return m, history


@dataclass(frozen=True)
class StepResponse:
    """Closed-loop heading step response."""

    step_deg: float
    backend: str
    rise_time_s: float  #: time to first reach 90 % of the step
    settling_time_s: float  #: last time |error| > band
    overshoot_deg: float  #: max excursion past the target
    band_deg: float
    final_error_deg: float
    times: np.ndarray
    yaws: np.ndarray


def heading_step_response(params: RobotParams, backend: str = "mujoco", step_deg: float = 90.0,
                          step_length_m: float = 1.0, band_deg: float = 2.0,
                          decisions: int = 4) -> StepResponse:
    """From rest at yaw 0: ``decisions`` decisions at heading ``step_deg``."""
    from camp_mujoco.sim import make_backend

    with make_backend(backend, empty_hall(), params=params) as b:
        b.reset(20.0, 20.0, 0.0)
        target = math.radians(step_deg)
        ts, ys = [np.zeros(1)], [np.zeros(1)]
        for _ in range(decisions):
            r = b.step_decision(target, step_length_m)
            ts.append(r.times)
            ys.append(r.yaws)
    t, y = np.concatenate(ts), np.unwrap(np.concatenate(ys))
    err = np.degrees(target - y)
    band = band_deg
    outside = np.nonzero(np.abs(err) > band)[0]
    settle = float(t[outside[-1] + 1]) if len(outside) and outside[-1] + 1 < len(t) else \
        (float("inf") if len(outside) else 0.0)
    reach = np.nonzero(np.degrees(y) >= 0.9 * step_deg)[0]
    return StepResponse(step_deg, backend, float(t[reach[0]]) if len(reach) else float("inf"),
                        settle, float(max(0.0, -err.min())), band, float(err[-1]), t, y)


def identify_kinematic_lags(params: RobotParams, n_sequences: int = 6, decisions: int = 10,
                            seed: int = 1, lag_v=(0.0, 0.05, 0.1, 0.2),
                            lag_omega=(0.0, 0.04, 0.08, 0.1, 0.12, 0.15, 0.2)) -> dict:
    """Grid search of the kinematic backend's first-order lags [s] minimising the mean
    per-decision end position error [m] + heading error [rad] x 0.5 m against MuJoCo on
    random decision sequences. Returns {"lag_v_s", "lag_omega_s", "table"}."""
    from camp_mujoco.sim.agreement import random_decisions, record_mujoco, replay_kinematic

    rng = np.random.default_rng(seed)
    seqs = [random_decisions(rng, decisions) for _ in range(n_sequences)]
    records = record_mujoco(params, seqs)
    table = []
    for lv in lag_v:
        for lw in lag_omega:
            pos, yaw, _, _ = replay_kinematic(
                params, records, kinematic_opts={"lag_v_s": lv, "lag_omega_s": lw,
                                                 "exact": True})
            table.append((lv, lw, float(pos.mean()), float(yaw.mean())))
    best = min(table, key=lambda r: r[2] + 0.5 * r[3])
    return {"lag_v_s": best[0], "lag_omega_s": best[1], "table": table}


@dataclass(frozen=True)
class CalibrationResult:
    track_multiplier: float
    ratio_before: np.ndarray  #: yaw-rate ratios with the ideal track (multiplier 1)
    ratio_after: np.ndarray  #: with the calibrated multiplier
    history: list
    step_mujoco: StepResponse
    step_kinematic: StepResponse
    lags: dict


def run_calibration(params: RobotParams | None = None) -> CalibrationResult:
    params = RobotParams() if params is None else params
    m, hist = calibrate_track_multiplier(params)
    cal = params.replace(track_multiplier=round(m, 3))
    before = np.array(hist[0]["ratios"])
    after = open_loop_yaw_ratio(cal)
    lags = identify_kinematic_lags(cal)
    return CalibrationResult(round(m, 3), before, after, hist,
                             heading_step_response(cal, "mujoco"),
                             heading_step_response(cal, "kinematic"), lags)
