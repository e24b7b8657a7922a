"""What one decision does to the robot, as a table for planners that know the map.

Decisions are rest-to-rest: each starts with the robot at rest and its heading settled on the
previous decision's heading, so the motion of a decision depends only on the previous
heading and the new one. `DecisionModel.from_backend` records, for every pair (previous
heading index p, action a), the path of one decision started at rest at the origin with
yaw ``p * 45 deg`` on an empty floor, sampled where the environment measures the radio
(every ``RADIO_STRIDE`` control ticks, ending at the last tick). Planners translate these
relative paths to any start position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camp_mujoco.world.layout import Goal, Layout, Rect

__all__ = ["DecisionModel"]


@dataclass(frozen=True)
class DecisionModel:
    """Relative decision paths.

    Attributes:
        offsets: (8, 8, S, 2) sample positions relative to the decision's start [m], for
            previous heading p (axis 0) and action a (axis 1); the last sample is the end.
        dt: (S,) time each sample stands for [s] (the interval before it).
        end_yaw_index: (8, 8) heading index the robot is settled on after the decision
            (normally ``a``).
        step_length: nominal step [m].
    """

    offsets: np.ndarray
    dt: np.ndarray
    end_yaw_index: np.ndarray
    step_length: float

    @property
    def n_samples(self) -> int:
        return self.offsets.shape[2]

    @classmethod
    def from_backend(cls, backend_name: str = "kinematic", step_length: float = 1.0,
                     params=None, radio_stride: int | None = None) -> "DecisionModel":
        """Measure the table on a backend (default kinematic) in an empty 200 m hall."""
        from camp_mujoco.envs.camp_nav import RADIO_STRIDE
        from camp_mujoco.sim import make_backend

        stride = RADIO_STRIDE if radio_stride is None else radio_stride
        hall = Layout(width=200.0, depth=200.0, resolution=1.0, obstacles=(),
                      start_region=Rect(99, 99, 101, 101), goal=Goal(1.0, 1.0, 0.5),
                      robot_radius=0.6)
        backend = make_backend(backend_name, hall, params=params)
        try:
            offsets, ends, dts = [], [], None
            for p in range(8):
                row, end_row = [], []
                for a in range(8):
                    backend.reset(100.0, 100.0, p * math.pi / 4)
                    res = backend.step_decision(a * math.pi / 4, step_length)
                    n = len(res.positions)
                    picks = slice((n - 1) % stride, None, stride)
                    row.append(res.positions[picks] - [100.0, 100.0])
                    yaw = res.pose[2]
                    end_row.append(int(round(yaw / (math.pi / 4))) % 8)
                    times = res.times[picks]
                    sample_dt = np.diff(times, prepend=0.0)
                    if dts is None:
                        dts = sample_dt
                    elif len(sample_dt) != len(dts):
                        raise RuntimeError("decisions of different durations cannot be tabulated")
                offsets.append(row)
                ends.append(end_row)
        finally:
            backend.close()
        return cls(offsets=np.array(offsets), dt=np.asarray(dts),
                   end_yaw_index=np.array(ends, dtype=int), step_length=float(step_length))
