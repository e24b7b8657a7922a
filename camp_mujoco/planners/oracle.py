"""The NDT oracle: the optimal policy for the CAMP reward on the known radio map.

A planner that knows everything the learner does not: the occupancy grid, the radio map
and the robot's decision model (`DecisionModel`). It solves the environment's own reward
(eq. 4.1-4.2, same weights, same constants) by undiscounted value iteration over a finite
MDP whose state is

    (grid cell of the robot, heading index it is settled on, serving cell)

and whose actions are the 8 headings. A transition translates the tabulated decision path
of (heading, action) to the cell centre, checks it against the inflated occupancy grid,
measures the radio along it (the same samples the env uses, every ``radio_stride``-th kept
for speed), runs the A3 rule (hysteresis, offset, time-to-trigger; timers start at zero in
each decision) and lands in the cell containing the end point. The progress term of R_delay
is taken between the centres of the start and landing cells (so it telescopes on the
discrete MDP); everything else is the env's reward. Terminal transitions reach
the goal (+100) or collide (-100). The optimal value is exact for this discretised MDP; run
in the environment (`OraclePolicy`), the policy is evaluated on the true continuous motion
like every other method, so its return is the upper bound learners are scored against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camp_mujoco.envs.reward import RewardParams, RewardWeights
from camp_mujoco.planners.decision_model import DecisionModel

__all__ = ["OracleSolution", "OraclePolicy", "oracle_mdp", "solve_oracle"]

_EPS = 1e-9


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

    def action(self, x: float, y: float, heading_index: int, serving: int) -> int:
        ny, nx = self.policy.shape[:2]
        ix = min(max(int(x / self.resolution), 0), nx - 1)
        iy = min(max(int(y / self.resolution), 0), ny - 1)
        return int(self.policy[iy, ix, heading_index % 8, serving])


def _transitions(layout, radio_map, radio_config, model: DecisionModel, weights: RewardWeights,
                 params: RewardParams, radio_stride: int, margin: float):
    """Rewards, next-state indices and terminal flags for every (state, action).

    Cell centres lie on a regular grid, so a decision path translated to every centre
    lands at the same offset inside its cells: each path sample is an integer shift of the
    grid (occupancy) and a fixed bilinear blend of four shifted grids (radio). That makes
    every array below (ny * nx,) per sample instead of (ny * nx, samples).
    """
    ny, nx = layout.shape
    n_pos = ny * nx
    n_cells = radio_map.n_cells
    res = layout.resolution
    centers = layout.cell_centers().reshape(-1, 2)
    # Conservative occupancy: the robot disc grown by `margin`, so a path that is free from
    # the cell centre stays free from anywhere in the cell.
    blocked_grid = layout.clearance(centers) < layout.robot_radius + margin  # (N,)
    goal = layout.goal
    d_before = np.hypot(centers[:, 0] - goal.x, centers[:, 1] - goal.y)
    rsrp_grid = np.moveaxis(np.asarray(radio_map.rsrp_dbm, np.float64), 0, -1).reshape(n_pos, n_cells)
    keep = np.arange(model.n_samples - 1, -1, -radio_stride)[::-1]  # always the last sample
    seg_starts = np.concatenate([[0], keep[:-1] + 1])
    dt_kept = np.add.reduceat(model.dt, seg_starts)
    hys, off = radio_config.hysteresis_db, radio_config.a3_offset_db
    ttt = radio_config.time_to_trigger_s
    span = params.rsrp_ceiling_dbm - params.rsrp_floor_dbm

    def d_goal_sq(rel: np.ndarray) -> np.ndarray:
        return (centers[:, 0] + (rel[0] - goal.x)) ** 2 + (centers[:, 1] + (rel[1] - goal.y)) ** 2

    # Integer shifts become slices of padded grids: blocked outside the hall, radio values
    # clamped at the edge (as RadioMap's bilinear lookup clamps).
    pad = int(np.ceil(np.abs(model.offsets).max() / res)) + 2
    blocked_pad = np.pad(blocked_grid.reshape(ny, nx), pad, constant_values=True)
    rsrp_pad = np.pad(rsrp_grid.reshape(ny, nx, n_cells), ((pad, pad), (pad, pad), (0, 0)),
                      mode="edge")

    def window(grid: np.ndarray, dy: int, dx: int) -> np.ndarray:
        return grid[pad + dy:pad + dy + ny, pad + dx:pad + dx + nx]

    def blocked_at(rel: np.ndarray) -> np.ndarray:
        """(N,) True where centre + rel lies in a blocked cell or outside the hall."""
        bx, by = math.floor(rel[0] / res + 0.5), math.floor(rel[1] / res + 0.5)
        return window(blocked_pad, by, bx).reshape(n_pos)

    def rsrp_at(rel: np.ndarray) -> np.ndarray:
        """(N, C) bilinear RSRP at centre + rel."""
        ox, oy = rel[0] / res, rel[1] / res
        fx, fy = math.floor(ox), math.floor(oy)
        tx, ty = ox - fx, oy - fy
        value = ((1 - tx) * (1 - ty) * window(rsrp_pad, fy, fx)
                 + tx * (1 - ty) * window(rsrp_pad, fy, fx + 1)
                 + (1 - tx) * ty * window(rsrp_pad, fy + 1, fx)
                 + tx * ty * window(rsrp_pad, fy + 1, fx + 1))
        return value.reshape(n_pos, n_cells)

    shape = (n_pos, 8, n_cells, 8)
    reward = np.zeros(shape)
    nxt = np.zeros(shape, dtype=np.int64)
    terminal = np.zeros(shape, dtype=bool)
    for p in range(8):
        for a in range(8):
            rel = model.offsets[p, a]  # (S, 2)
            n_samples = len(rel)
            first_goal = np.full(n_pos, n_samples)
            first_hit = np.full(n_pos, n_samples)
            for k in range(n_samples):
                hit_goal = d_goal_sq(rel[k]) <= goal.tolerance ** 2
                first_goal = np.where((first_goal == n_samples) & hit_goal, k, first_goal)
                first_hit = np.where((first_hit == n_samples) & blocked_at(rel[k]), k, first_hit)
            rsrp_kept = [rsrp_at(rel[k]) for k in keep]
            reached = first_goal < first_hit  # the goal counts if reached before the hit
            collided = ~reached & (first_hit < n_samples)
            # the path ends at the goal sample, or at the sample before the collision
            end = np.where(reached, first_goal,
                           np.where(collided, np.maximum(first_hit - 1, 0), n_samples - 1))
            end_x = centers[:, 0] + rel[end, 0]
            end_y = centers[:, 1] + rel[end, 1]
            ex = np.clip(np.floor(end_x / res).astype(np.int64), 0, nx - 1)
            ey = np.clip(np.floor(end_y / res).astype(np.int64), 0, ny - 1)
            # Progress is measured between the cell centres the MDP moves between, so it
            # telescopes exactly on the discrete MDP (a short move that stays in its cell
            # earns nothing): every cycle has negative return and value iteration converges.
            d_after = d_before[ey * nx + ex]
            r_delay = np.where(
                collided, -params.collision_penalty,
                np.where(reached, params.goal_reward,
                         -(d_after - d_before) / model.step_length - params.time_penalty))
            p_next = model.end_yaw_index[p, a]
            kept_rsrp = np.stack(rsrp_kept, axis=1)  # (N, K, C)
            live = (keep[None, :] <= end[:, None])
            live[:, 0] = True
            for s in range(n_cells):
                # Without any entering condition on the path the serving cell stays s: the
                # mean is a masked average. Only the other rows need the A3 loop.
                rs = kept_rsrp[:, :, s]
                rsrp_sum = np.where(live, rs, 0.0).sum(1)
                count = live.sum(1).astype(float)
                handovers = np.zeros(n_pos)
                serving_end = np.full(n_pos, s)
                others = np.delete(kept_rsrp, s, axis=2)
                active = np.flatnonzero(((others - hys > rs[:, :, None] + off).any(2)
                                         & live).any(1))
                if active.size:
                    sub = kept_rsrp[active]
                    sub_live = live[active]
                    sub_rows = np.arange(active.size)
                    serving = np.full(active.size, s)
                    timers = np.zeros((active.size, n_cells))
                    sub_ho = np.zeros(active.size)
                    sub_sum = np.zeros(active.size)
                    for j in range(len(keep)):
                        r = sub[:, j]
                        lv = sub_live[:, j]
                        rp = r[sub_rows, serving]
                        entering = r - hys > rp[:, None] + off
                        entering[sub_rows, serving] = False
                        timers = np.where(entering & lv[:, None], timers + dt_kept[j], 0.0)
                        ready = entering & lv[:, None] & (timers >= ttt - _EPS)
                        fire = ready.any(1) & lv
                        if fire.any():
                            best = np.argmax(np.where(ready, r, -np.inf), axis=1)
                            serving = np.where(fire, best, serving)
                            timers[fire] = 0.0
                            sub_ho += fire
                        sub_sum += np.where(lv, r[sub_rows, serving], 0.0)
                    rsrp_sum[active] = sub_sum
                    handovers[active] = sub_ho
                    serving_end[active] = serving
                serving = serving_end
                q_norm = np.clip((rsrp_sum / np.maximum(count, 1) - params.rsrp_floor_dbm) / span,
                                 0.0, 1.0)
                r_signal = params.signal_scale * (q_norm ** 2 - 1.0)
                r_handover = -params.handover_penalty * handovers
                reward[:, p, s, a] = (weights.delay * r_delay + weights.signal * r_signal
                                      + weights.handover * r_handover)
                terminal[:, p, s, a] = reached | collided
                nxt[:, p, s, a] = ((ey * nx + ex) * 8 + p_next) * n_cells + serving
    return reward, nxt, terminal


def oracle_mdp(layout, radio_map, radio_config, model: DecisionModel,
               weights: RewardWeights = RewardWeights(), params: RewardParams = RewardParams(),
               radio_stride: int = 3, margin: float | None = None):
    """The discretised MDP itself: ``(reward, next_state, terminal)``, each (n_states, 8),
    states flattened from (iy, ix, heading, serving) in C order."""
    margin = layout.resolution / math.sqrt(2.0) if margin is None else float(margin)
    reward, nxt, terminal = _transitions(layout, radio_map, radio_config, model, weights,
                                         params, radio_stride, margin)
    n = reward.shape[0] * 8 * radio_map.n_cells
    # (N, p, s, a) -> (N, p, s) rows, matching next_state = ((cell * 8) + p) * C + s
    return reward.reshape(n, 8), nxt.reshape(n, 8), terminal.reshape(n, 8)


def solve_oracle(layout, radio_map, radio_config, model: DecisionModel,
                 weights: RewardWeights = RewardWeights(), params: RewardParams = RewardParams(),
                 radio_stride: int = 3, margin: float | None = None,
                 max_iterations: int = 5000, tolerance: float = 1e-6) -> OracleSolution:
    """Optimal undiscounted values and policy of the discretised CAMP MDP.

    Args:
        layout, radio_map, radio_config: the scenario's geometry, map and A3 parameters.
        model: the decision table (`DecisionModel.from_backend`).
        weights, params: the reward to optimise (the env's).
        radio_stride: keep every n-th of the model's radio samples (speed vs fidelity).
        margin: extra clearance [m] required in planning (default: half a cell diagonal,
            so a path free from a cell's centre is free from anywhere in the cell).
        max_iterations, tolerance: value-iteration stopping rule (max |change| < tolerance).

    States whose every action collides (inside the inflated obstacles) get the collision
    value; the iteration converges because every cycle of the MDP has negative return
    (the progress term telescopes, the time and signal terms are <= 0).
    """
    ny, nx = layout.shape
    n_cells = radio_map.n_cells
    reward, nxt, terminal = oracle_mdp(layout, radio_map, radio_config, model, weights, params,
                                       radio_stride, margin)
    n_states = reward.shape[0]
    cont = ~terminal
    value = np.zeros(n_states)
    for iteration in range(1, max_iterations + 1):
        q = reward + np.where(cont, value[nxt], 0.0)
        new = q.max(axis=1)
        change = np.abs(new - value).max()
        value = new
        if change < tolerance:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in {max_iterations} sweeps "
                           f"(last change {change:.3g})")
    q = reward + np.where(cont, value[nxt], 0.0)
    shape = (ny, nx, 8, n_cells)
    return OracleSolution(value=value.reshape(shape), policy=q.argmax(1).reshape(shape),
                          q=q.reshape(shape + (8,)), iterations=iteration,
                          resolution=layout.resolution)


class OraclePolicy:
    """The oracle as a policy for a CampNav env.

    It is privileged by design: it reads the robot's pose and serving cell from the env.
    The discrete MDP assumes the robot is settled on a compass heading; after a reversal it
    may be some degrees off, so each candidate action is first simulated from the true pose
    with the kinematic model (a safety filter): actions whose path would collide are
    skipped, and the best remaining one by the oracle's Q-value is taken.
    """

    def __init__(self, env, solution: OracleSolution):
        from camp_mujoco.sim import make_backend

        self.env = env.unwrapped
        self.solution = solution
        self._probe = make_backend("kinematic", self.env.layout, params=self.env.robot_params)

    def __call__(self, obs) -> int:
        x, y, yaw = self.env.backend.pose
        heading = int(round(yaw / (math.pi / 4))) % 8
        serving = int(self.env._handover.serving)
        sol = self.solution
        ny, nx = sol.policy.shape[:2]
        ix = min(max(int(x / sol.resolution), 0), nx - 1)
        iy = min(max(int(y / sol.resolution), 0), ny - 1)
        q = sol.q[iy, ix, heading, serving]
        for action in np.argsort(-q, kind="stable"):
            self._probe.set_pose((x, y, yaw))
            if not self._probe.step_decision(float(action) * math.pi / 4,
                                             self.env.step_length).collided:
                return int(action)
        return int(np.argmax(q))
