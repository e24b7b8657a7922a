"""How well the kinematic backend reproduces the MuJoCo backend.

`compare_backends` drives both backends with the same random decision sequences (random
compass heading or random angle, fixed step length) in an empty hall and reports

* **per-decision** error: before every decision the kinematic backend is placed at the
  MuJoCo pose (decisions are rest-to-rest: MuJoCo is at rest after its previous decision,
  up to its small measured residual velocities; the kinematic backend starts from exact
  rest), both run the decision, and the end-of-decision position [m] and heading [rad]
  differences are recorded;
* **open-loop** error: both start from the same pose and run the whole sequence on their
  own; the error after the last decision (accumulated drift).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camp_mujoco.robot.params import RobotParams
from camp_mujoco.robot.tracker import wrap_angle
from camp_mujoco.world.layout import Goal, Layout, Rect

__all__ = ["Agreement", "compare_backends", "empty_hall", "random_decisions", "record_mujoco",
           "replay_kinematic"]


def empty_hall(size: float = 40.0) -> Layout:
    """An obstacle-free square hall of ``size`` x ``size`` m for calibration and agreement
    runs."""
    return Layout(width=size, depth=size, resolution=0.2, obstacles=(),
                  start_region=Rect(1, 1, size - 1, size - 1), goal=Goal(size - 2, size - 2, 1),
                  robot_radius=0.6)


def random_decisions(rng: np.random.Generator, n: int, compass_fraction: float = 0.5
                     ) -> np.ndarray:
    """``n`` headings [rad]: a compass heading (k * 45 deg) with probability
    ``compass_fraction``, else uniform in [-pi, pi)."""
    compass = rng.integers(0, 8, n) * (math.pi / 4)
    anyang = rng.uniform(-math.pi, math.pi, n)
    return np.where(rng.random(n) < compass_fraction, compass, anyang)


@dataclass(frozen=True)
class Agreement:
    n_sequences: int
    decisions_per_sequence: int
    step_length_m: float
    per_decision_pos: np.ndarray  #: (N,) end-of-decision position errors [m]
    per_decision_yaw: np.ndarray  #: (N,) |heading| errors [rad]
    open_loop_pos: np.ndarray  #: (S,) position error after the last decision [m]
    open_loop_yaw: np.ndarray  #: (S,) heading error after the last decision [rad]

    def summary(self) -> dict[str, float]:
        f = float
        return {
            "per_decision_pos_mean_m": f(self.per_decision_pos.mean()),
            "per_decision_pos_p95_m": f(np.percentile(self.per_decision_pos, 95)),
            "per_decision_pos_max_m": f(self.per_decision_pos.max()),
            "per_decision_yaw_mean_deg": f(np.degrees(self.per_decision_yaw.mean())),
            "per_decision_yaw_p95_deg": f(np.degrees(np.percentile(self.per_decision_yaw, 95))),
            "per_decision_yaw_max_deg": f(np.degrees(self.per_decision_yaw.max())),
            "open_loop_pos_mean_m": f(self.open_loop_pos.mean()),
            "open_loop_pos_max_m": f(self.open_loop_pos.max()),
            "open_loop_yaw_mean_deg": f(np.degrees(self.open_loop_yaw.mean())),
            "open_loop_yaw_max_deg": f(np.degrees(self.open_loop_yaw.max())),
        }


def _yaw_err(a: float, b: float) -> float:
    return abs(wrap_angle(a - b))


def record_mujoco(params: RobotParams, seqs, step_length_m: float = 1.0) -> list[list[tuple]]:
    """Run MuJoCo on each heading sequence from (20, 20, 0) in an empty hall; per decision
    record (start pose, heading, end pose)."""
    from camp_mujoco.sim import make_backend

    out = []
    with make_backend("mujoco", empty_hall(40.0), params=params) as mj:
        for seq in seqs:
            mj.reset(20.0, 20.0, 0.0)
            rec = []
            for h in seq:
                start = mj.pose
                r = mj.step_decision(h, step_length_m)
                rec.append((start, float(h), r.pose))
            out.append(rec)
    return out


def replay_kinematic(params: RobotParams, records, step_length_m: float = 1.0,
                     kinematic_opts: dict | None = None):
    """Per-decision and open-loop errors of the kinematic backend against MuJoCo records.
    Returns (pd_pos, pd_yaw, ol_pos, ol_yaw) arrays."""
    from camp_mujoco.sim import make_backend

    kopts = kinematic_opts or {}
    pd_pos, pd_yaw, ol_pos, ol_yaw = [], [], [], []
    lay = empty_hall(40.0)
    with make_backend("kinematic", lay, params=params, **kopts) as kin, \
            make_backend("kinematic", lay, params=params, **kopts) as kin_ol:
        for rec in records:
            kin_ol.reset(20.0, 20.0, 0.0)
            for pose, h, end in rec:
                kin.set_pose(pose)
                rk = kin.step_decision(h, step_length_m)
                kin_ol.step_decision(h, step_length_m)
                pd_pos.append(math.dist(end[:2], rk.pose[:2]))
                pd_yaw.append(_yaw_err(end[2], rk.pose[2]))
            ol_pos.append(math.dist(rec[-1][-1][:2], kin_ol.pose[:2]))
            ol_yaw.append(_yaw_err(rec[-1][-1][2], kin_ol.pose[2]))
    return tuple(np.array(a) for a in (pd_pos, pd_yaw, ol_pos, ol_yaw))


def compare_backends(params: RobotParams | None = None, n_sequences: int = 5,
                     decisions: int = 10, step_length_m: float = 1.0, seed: int = 0,
                     kinematic_opts: dict | None = None) -> Agreement:
    """Run both backends on the same random sequences; see the module docstring.
    ``kinematic_opts`` default to the identified lags (`camp_mujoco.sim.KINEMATIC_LAG`)."""
    params = RobotParams() if params is None else params
    rng = np.random.default_rng(seed)
    seqs = [random_decisions(rng, decisions) for _ in range(n_sequences)]
    records = record_mujoco(params, seqs, step_length_m)
    arrays = replay_kinematic(params, records, step_length_m, kinematic_opts)
    return Agreement(n_sequences, decisions, step_length_m, *arrays)
