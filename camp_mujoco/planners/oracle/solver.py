"""Value iteration on the oracle's MDP (`solve_oracle`) and its result (`OracleSolution`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camp_mujoco.envs.reward import RewardParams, RewardWeights
from camp_mujoco.planners.decision_model import DecisionModel
from camp_mujoco.planners.oracle.mdp import oracle_mdp

__all__ = ["OracleSolution", "solve_oracle"]


@dataclass(frozen=True)
class OracleSolution:
    """Value iteration result.

    Attributes:
        value: (ny, nx, 8, C) optimal undiscounted return from each state.
        policy: (ny, nx, 8, C) optimal action.
        q: (ny, nx, 8, C, 8) action values.
        iterations: value-iteration sweeps until convergence.
        resolution: grid cell size [m].
    """

    value: np.ndarray
    policy: np.ndarray
    q: np.ndarray
    iterations: int
    resolution: float

    def _index(self, x: float, y: float) -> tuple[int, int]:
        ny, nx = self.policy.shape[:2]
        ix = min(max(int(x / self.resolution), 0), nx - 1)
        iy = min(max(int(y / self.resolution), 0), ny - 1)
        return iy, ix

    def action(self, x: float, y: float, heading_index: int, serving: int) -> int:
        iy, ix = self._index(x, y)
        return int(self.policy[iy, ix, heading_index % 8, serving])

    def value_at(self, x: float, y: float, yaw: float, serving: int) -> float:
        """V of the state containing the pose (the heading rounded to the compass), as
        stored: its progress terms start from the cell's centre."""
        iy, ix = self._index(x, y)
        heading = int(round(yaw / (math.pi / 4))) % 8
        return float(self.value[iy, ix, heading, serving])

    def value_from_pose(self, x: float, y: float, yaw: float, serving: int,
                        goal_xy: tuple[float, float], step_length: float) -> float:
        """V at the pose itself: `value_at` with the progress re-based from the cell centre
        to the pose (the progress terms telescope, so a robot that is ``d`` farther from the
        goal than its cell centre collects ``d / step_length`` more progress)."""
        iy, ix = self._index(x, y)
        cx, cy = (ix + 0.5) * self.resolution, (iy + 0.5) * self.resolution
        d_pose = math.hypot(x - goal_xy[0], y - goal_xy[1])
        d_centre = math.hypot(cx - goal_xy[0], cy - goal_xy[1])
        return self.value_at(x, y, yaw, serving) + (d_pose - d_centre) / step_length


def solve_oracle(layout, radio_map, radio_config, model: DecisionModel,
                 weights: RewardWeights = RewardWeights(), params: RewardParams = RewardParams(),
                 radio_stride: int = 1, margin: float | None = None, robust: bool = False,
                 goal_margin: float | None = None, max_iterations: int = 5000,
                 tolerance: float = 1e-6) -> OracleSolution:
    """Optimal undiscounted values and policy of the discretised CAMP MDP.

    Args:
        layout, radio_map, radio_config: the scenario's geometry, map and A3 parameters.
        model: the decision table (`DecisionModel.from_backend`).
        weights, params: the reward to optimise (the env's).
        radio_stride: keep every n-th of the model's radio samples (1: all of them, the
            env's own 40 ms samples; larger values are faster and optimistic about
            handovers, since a short excursion past the A3 threshold can fall between them).
        margin: extra clearance [m] required in planning (default: half a cell diagonal,
            so a path free from a cell's centre is free from anywhere in the cell).
        robust: count a transition's handovers as the worst case over the paths from the
            cell's centre and its four corners (pessimistic: on 'thesis' it rules out the
            handover-free route the real robot can take); default False: the centre path.
        goal_margin: the goal counts within its tolerance plus this [m] (default: half a
            cell diagonal).
        max_iterations, tolerance: value-iteration stopping rule (max |change| < tolerance).

    States whose every action collides (inside the inflated obstacles) get the collision
    value; the iteration converges because every cycle of the MDP has negative return
    (the progress term telescopes, the time and signal terms are <= 0).
    """
    ny, nx = layout.shape
    n_cells = radio_map.n_cells
    reward, nxt, terminal = oracle_mdp(layout, radio_map, radio_config, model, weights, params,
                                       radio_stride, margin, robust, goal_margin)
    n_states = reward.shape[0]
    # action-major (8, n) arrays (the max over actions is then 7 element-wise maxima), and
    # a terminal transition leads to an extra state of value 0 (one gather per sweep)
    target = np.ascontiguousarray(np.where(terminal, n_states, nxt).T)
    reward = np.ascontiguousarray(reward.T)
    del nxt, terminal
    value = np.zeros(n_states + 1)
    q = np.empty_like(reward)
    new = np.empty(n_states)
    for iteration in range(1, max_iterations + 1):
        np.take(value, target, out=q)
        q += reward
        q.max(axis=0, out=new)
        change = float(np.abs(new - value[:-1]).max())
        value[:-1] = new
        if change < tolerance:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in {max_iterations} sweeps "
                           f"(last change {change:.3g})")
    np.take(value, target, out=q)
    q += reward
    value = value[:-1]
    shape = (ny, nx, 8, n_cells)
    return OracleSolution(value=value.reshape(shape), policy=q.argmax(0).reshape(shape),
                          q=q.T.reshape(shape + (8,)), iterations=iteration,
                          resolution=layout.resolution)
