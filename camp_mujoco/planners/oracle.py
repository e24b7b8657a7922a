"""The NDT oracle: the best policy we can compute for the CAMP reward on the known radio map.

A planner that knows everything the learner does not: the occupancy grid, the radio map,
the robot's decision model and the exact env dynamics. It has two parts.

**1. Value iteration** (`solve_oracle`) on a finite MDP whose state is

    (grid cell of the robot, heading index it is settled on, serving cell)

and whose actions are the 8 headings, for the env's own reward (eq. 4.1-4.2, same weights,
same constants, the terms of `envs.reward.reward_terms_batch`), undiscounted, like the
evaluation. A transition translates the tabulated
decision path of (heading, action) (`DecisionModel`) to the cell centre, checks it against
the inflated occupancy grid (grown by half a cell diagonal, so a path free from the centre
is free from anywhere in the cell), measures the radio at the env's own samples (every
40 ms; ``radio_stride=1``) and runs the A3 rule (hysteresis, offset, time-to-trigger) on
them (`a3_along_paths`, equal to `A3HandoverTracker`). The goal counts within its
tolerance plus half a cell diagonal (``goal_margin``), so that a transition the model calls
non-terminal does not reach the goal from anywhere in the cell either. The progress term of
R_delay is taken between the centres of the start and landing cells (so it telescopes on the
discrete MDP); everything else is the env's reward. Terminal transitions reach the goal
(+100) or collide (-100). ``robust=True`` (not the default) counts a transition's handovers
as the worst case over the paths from the cell's centre and its four corners.

**2. The policy** (`OraclePolicy`) acts on the real env. At every decision it simulates the
next two decisions exactly (all 8 x 8), from the env's true state (pose, yaw, serving cell
and A3 timers), with `EnvReplica` (the env's own task model, `envs.task_model`, 8 and then
64 decisions per vectorised call: the same numbers as ``env.step`` on the kinematic env),
and adds the
value function at the landing pose, re-based from the cell centre to the pose
(`OracleSolution.value_from_pose`). On the kinematic env it also plans before acting
(*fortified*): at its first decision it simulates its own closed-loop rollout and the A*
baseline's (`AStarPolicy`) to termination or truncation in the replica, follows the better
action sequence, and re-plans only if the env ever leaves the predicted states. The env is
deterministic and the replica exact, so the oracle's return from a start is
``max(own rollout, A*)`` and never below A*'s.

**Root cause of the old oracle's loss to A*, measured** (scenario 'thesis', the 10 fixed
evaluation starts, full reward; the old oracle: this MDP with radio samples thinned to
every 120 ms and no goal margin, acted on by reading the Q of the robot's cell at its
rounded heading, with a collision filter). It scored 110.3 against A*'s 111.3 and drove
1.72x the shortest path. Its values at the starts promised about 120, 10 above A*, from a
handover-free route: the starts lie in the east cell, the goal in the west cell, and a
narrow band near x = 24..33 m, y = 23..31 m, where the west cell is never 3 dB (the
hysteresis) above the east one for the 256 ms time-to-trigger, leads to the goal circle. The
plan threads that band with the A3 margin passing within fractions of a dB of the trigger,
which the cell model (paths from cell centres) predicts but the robot, anywhere in its
0.2 m cell (the margin changes by about 1 dB, up to 5 dB, over half a cell), misses: on all
10 starts it took the detour *and* paid one handover (-10), where the model predicted none;
near the band, where the cell values disagree with what the true pose allows, it dithered
(the loops of the trajectory figure). Other candidates, measured on the same rollouts: the
oracle is undiscounted like the evaluation; the collision filter never overrode the plan
(0 of 575 decisions); the per-decision error of the other reward terms was small (median
0.05, p90 0.12: the cell-centre offset of the progress term, which telescopes); the cell
model's terminal test disagreed with the env's 7 times on 6 starts (the goal a decision early
or late at 0.97-1.41 m from its centre, and "collisions" inside the planning margin that
the robot does not have), which costs little but adds to the dithering. Ablation (mean
return; A* 111.3):

    cell-Q policy, 120 ms samples (old)                  110.3   1 handover per start
    cell-Q policy, 40 ms samples                         111.0   1 handover per start
    exact 1-step lookahead, 120 ms / 40 ms samples       50.1 / 74.1  (2-3 starts wander
                                                         to the 1000-decision limit)
    exact 2-step lookahead, 120 ms / 40 ms samples       97.2 / 120.0  (no handovers)
    + goal margin (this module's defaults)               120.2   own plan wins on 10/10
    robust=True, 2-step lookahead, no goal margin        113.5   no handover-free route

So the fix is acting from the true state with the env's own model (the exact two-step
lookahead), on values of a model that samples the radio as the env does. The fortification
changes nothing on 'thesis'; it guards the starts where the value function's residual errors
leave the own rollout slightly below A*'s (2-3 of 10 starts on 'dense_aisles', 'long_hall'
and 'open_hall', by 0.05-0.75).

**Residual mismatch** of the value function (the lookahead makes the next two decisions
exact; later ones are only as good as ``V``): the robot's offset inside its cell (the MDP
plans from the centre; the progress is re-based for the tail, but the A3 margins, the goal
test and the signal term are the centre's), the heading error a reversal leaves (the MDP
assumes every decision starts settled on a compass heading; a reversal ends about 12
degrees short), A3 timers (reset at each decision in the MDP; the env carries them), and the
radio samples of a decision cut short by the goal or a collision (the MDP keeps its fixed
sample times). The value at a start is therefore an estimate of what the policy achieves,
not a bound. The policy is an upper reference, not a proven optimum: on a 6 x 5 m test map
(0.25 m cells) it matches or beats the best of all 8**4 action sequences in the env (within
0.001) and comes within 0.25 of the best of all 8**5 (``tests/planners/test_oracle.py``).
On the MuJoCo env the replica is only a model (the backends agree to about 0.13 m over 10
decisions), so the policy runs the lookahead closed-loop there, without the fortification.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camp_mujoco.envs.reward import RewardParams, RewardWeights, combine, reward_terms_batch
from camp_mujoco.planners.decision_model import DecisionModel

__all__ = ["OracleSolution", "OraclePolicy", "oracle_mdp", "solve_oracle", "a3_along_paths"]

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


def a3_along_paths(rsrp: np.ndarray, serving: int, live: np.ndarray, dt: np.ndarray,
                   hysteresis_db: float, offset_db: float, time_to_trigger_s: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The A3 rule of `A3HandoverTracker` along many paths at once, timers starting at zero.

    Args:
        rsrp: (C, N, S) RSRP of every cell at the S samples of N paths [dBm].
        serving: serving cell at the start of every path.
        live: (N, S) samples that exist (a path cut short ends early).
        dt: (S,) time each sample stands for [s].

    Returns:
        (handovers (N,), serving cell after each sample (N, S)).

    The entering condition of each neighbour is evaluated at every sample. With a constant
    ``dt`` a timer reaches the time-to-trigger at sample k exactly when the condition held
    at the last L samples (L the samples the tracker's timer needs), which a running count
    gives; otherwise the timer is the time since the last sample where the condition
    failed. The first sample where any timer is ready hands over to the strongest ready
    neighbour and resets every timer; the loop repeats on the paths that handed over.
    """
    n_cells, n, s_len = rsrp.shape
    k = np.arange(s_len)
    dt = np.asarray(dt, dtype=float)
    cum = np.cumsum(dt)
    cum0 = np.concatenate([[0.0], cum])
    steady = s_len < 2 or np.ptp(dt) <= 1e-12
    need = int(np.searchsorted(cum - cum[:1], time_to_trigger_s - _EPS)) + 1  # samples from a reset
    after = np.full((n, s_len), serving, dtype=np.int64)
    handovers = np.zeros(n, dtype=np.int64)
    if n_cells < 2 or n == 0 or (steady and need > s_len):
        return handovers, after
    rows = np.arange(n)
    sub = rsrp
    current = np.full(n, serving, dtype=np.int64)
    start = np.zeros(n, dtype=np.int64)
    first_pass = True
    while rows.size:
        m = rows.size
        ar = np.arange(m)
        rp = sub[serving] if first_pass else sub[current, ar]  # (m, S)
        entering = sub - hysteresis_db > rp + offset_db  # the tracker's own expression
        if first_pass:
            entering[serving] = False
        else:
            entering[current, ar] = False
        mask = live[rows]
        if not first_pass:
            mask = mask & (k[None, :] >= start[:, None])
        entering &= mask
        has = entering.any(axis=(0, 2))
        if not has.all():
            if not has.any():
                break
            rows, sub, entering, current = rows[has], sub[:, has], entering[:, has], current[has]
            m = rows.size
            ar = np.arange(m)
        if steady:
            # held on [k - need + 1, k] <=> the running count grew by `need` over it (a run
            # cannot start before the last reset: entering is False before `start`)
            run = np.cumsum(entering, axis=2, dtype=np.int32)
            fire = np.zeros(entering.shape, dtype=bool)
            fire[:, :, need - 1] = run[:, :, need - 1] == need
            if need < s_len:
                fire[:, :, need:] = (run[:, :, need:] - run[:, :, :-need]) == need
        else:
            last_off = np.maximum.accumulate(np.where(entering, -1, k), axis=2)
            held_s = cum0[k + 1] - cum0[np.minimum(last_off + 2, k + 1)]  # since first held
            fire = entering & (held_s >= time_to_trigger_s - _EPS)
        fire_any = fire.any(axis=0)  # (m, S)
        fired = fire_any.any(axis=1)
        if not fired.any():
            break
        rows, sub, fire, fire_any = rows[fired], sub[:, fired], fire[:, fired], fire_any[fired]
        m = rows.size
        ar = np.arange(m)
        first = fire_any.argmax(axis=1)
        ready = fire[:, ar, first]  # (C, m)
        best = np.argmax(np.where(ready, sub[:, ar, first], -np.inf), axis=0)
        handovers[rows] += 1
        after[rows] = np.where(k[None, :] >= first[:, None], best[:, None], after[rows])
        current = best
        start = first + 1
        first_pass = False
    return handovers, after


def _block(grid: np.ndarray, size: int, reduce) -> np.ndarray:
    """out[i, j] = reduce(grid[i:i + size, j:j + size]) (the last rows/columns are cut)."""
    out = grid[: grid.shape[0] - size + 1, : grid.shape[1] - size + 1].copy()
    for dy in range(size):
        for dx in range(size):
            if dy or dx:
                reduce(out, grid[dy: dy + out.shape[0], dx: dx + out.shape[1]], out=out)
    return out


def _transitions(layout, radio_map, radio_config, model: DecisionModel, weights: RewardWeights,
                 params: RewardParams, radio_stride: int, margin: float, robust: bool,
                 goal_margin: float = 0.0, exhaustive: bool = False):
    """Rewards, next-state indices and terminal flags for every (state, action).

    Cell centres lie on a regular grid, so a decision path translated to every centre
    lands at the same offset inside its cells: each path sample is an integer shift of the
    grid (occupancy) and a fixed bilinear blend of four shifted grids (radio). That makes
    every array below (ny * nx,) per sample instead of (ny * nx, samples).

    The A3 rule only needs the full per-sample computation on few paths. Bilinear values
    lie between the grid values around them, so per sample a block minimum / maximum of
    the RSRP differences bounds every path started anywhere in the cell (``robust``; the
    centre only otherwise). A path is *quiet* (no handover from any start in the cell) when
    no neighbour can meet the entering condition at any of its samples, and *single* when
    the neighbours ready at the first sample where a timer can reach the time-to-trigger are
    known (each surely met the condition at every sample so far, or surely failed it once),
    at least one is, and nothing can meet the condition after that handover to the strongest
    of them (if several, the strongest at the centre; with ``robust`` only one may be ready).
    All other paths (the handover fringes, and
    paths cut short by the goal or a collision) run `a3_along_paths` on the exact samples,
    from the centre and, if ``robust``, from the four corners. The signal term's sums over
    full paths are correlations of the RSRP grid with the path's bilinear footprint.
    ``exhaustive`` runs every path through `a3_along_paths` (and every non-colliding one from
    the corners): the reference the shortcuts are tested against.
    """
    from scipy.signal import fftconvolve

    ny, nx = layout.shape
    n_pos = ny * nx
    n_cells = radio_map.n_cells
    res = layout.resolution
    centers = layout.cell_centers().reshape(-1, 2)
    # Conservative occupancy: the robot disc grown by `margin`, so a path that is free from
    # the cell centre stays free from anywhere in the cell.
    blocked_grid = layout.clearance(centers) < layout.robot_radius + margin  # (N,)
    goal = layout.goal
    goal_radius_sq = (goal.tolerance + goal_margin) ** 2
    d_before = np.hypot(centers[:, 0] - goal.x, centers[:, 1] - goal.y)
    keep = np.arange(model.n_samples - 1, -1, -radio_stride)[::-1]  # always the last sample
    seg_starts = np.concatenate([[0], keep[:-1] + 1])
    dt_kept = np.add.reduceat(model.dt, seg_starts)
    n_kept = len(keep)
    hys, off = radio_config.hysteresis_db, radio_config.a3_offset_db
    thr = hys + off
    ttt = radio_config.time_to_trigger_s
    # the kept sample at which a condition holding from the first sample fires
    j_fire = int(np.searchsorted(np.cumsum(dt_kept) - dt_kept[0], ttt - _EPS))
    half = 0.5 * res
    starts = [(0.0, 0.0)]
    if robust:
        starts += [(-half, -half), (half, -half), (-half, half), (half, half)]
    block = 3 if robust else 2  # grid centres around a cell-sized square / one point

    def d_goal_sq(rel: np.ndarray) -> np.ndarray:
        return (centers[:, 0] + (rel[0] - goal.x)) ** 2 + (centers[:, 1] + (rel[1] - goal.y)) ** 2

    # Integer shifts become slices of padded grids: blocked outside the hall, radio values
    # clamped at the edge (as RadioMap's bilinear lookup clamps).
    pad = int(np.ceil(np.abs(model.offsets).max() / res)) + 4
    blocked_pad = np.pad(blocked_grid.reshape(ny, nx), pad, constant_values=True)
    rsrp = np.asarray(radio_map.rsrp_dbm, np.float64)  # (C, ny, nx)
    rsrp_pad = np.pad(rsrp, ((0, 0), (pad, pad), (pad, pad)), mode="edge")  # (C, py, px)

    def window(grid: np.ndarray, dy: int, dx: int) -> np.ndarray:
        return grid[pad + dy:pad + dy + ny, pad + dx:pad + dx + nx]

    def blocked_at(rel: np.ndarray) -> np.ndarray:
        """(N,) True where centre + rel lies in a blocked cell or outside the hall."""
        bx, by = math.floor(rel[0] / res + 0.5), math.floor(rel[1] / res + 0.5)
        return window(blocked_pad, by, bx).reshape(n_pos)

    # Bounds of the A3 margins. diff[s][n] = RSRP_n - RSRP_s on the padded grid; a block
    # grid B[i, j] bounds every bilinear value whose four grid centres lie in the block
    # starting at (i, j).
    diff = {(s, n): rsrp_pad[n] - rsrp_pad[s] for s in range(n_cells) for n in range(n_cells)
            if n != s}
    maybe, surely, may_enter = {}, {}, {}  # (s, n) / (s, n) / s -> padded bool grids
    tie = 1e-9  # [dB]: rounding of the bilinear blend never crosses a bound
    for (s, n), d in diff.items():
        maybe[s, n] = np.pad(_block(d, block, np.maximum) > thr - tie,
                             ((0, block - 1), (0, block - 1)))
        surely[s, n] = np.pad(_block(d, block, np.minimum) > thr + tie,
                              ((0, block - 1), (0, block - 1)))
    for s in range(n_cells):
        if n_cells > 1:
            may_enter[s] = np.logical_or.reduce([maybe[s, n] for n in range(n_cells) if n != s])
    # where some entering condition may or may not hold depending on the start in the cell:
    # only paths through such samples can hand over differently from the corners
    unsure = (np.logical_or.reduce([maybe[key] & ~surely[key] for key in maybe])
              if maybe else np.zeros_like(blocked_pad))

    iy_all, ix_all = np.divmod(np.arange(n_pos), nx)

    flat = [rsrp_pad[c].reshape(-1) for c in range(n_cells)]
    row_stride = rsrp_pad.shape[2]

    def gather(rows: np.ndarray, rel: np.ndarray, sx: float, sy: float, samples: np.ndarray
               ) -> np.ndarray:
        """(C, m, len(samples)) bilinear RSRP at the given kept samples of the paths from
        the centres of ``rows`` shifted by (sx, sy)."""
        ks = keep[samples]
        ox, oy = (rel[ks, 0] + sx) / res, (rel[ks, 1] + sy) / res
        fx, fy = np.floor(ox).astype(np.int64), np.floor(oy).astype(np.int64)
        tx, ty = ox - fx, oy - fy
        base = ((iy_all[rows] + pad) * row_stride + ix_all[rows] + pad)[:, None] \
            + (fy * row_stride + fx)[None, :]
        out = np.empty((n_cells, len(rows), len(ks)))
        for c in range(n_cells):
            g = flat[c]
            out[c] = ((1 - tx) * (1 - ty) * g.take(base) + tx * (1 - ty) * g.take(base + 1)
                      + (1 - tx) * ty * g.take(base + row_stride)
                      + tx * ty * g.take(base + row_stride + 1))
        return out

    def footprint_sums(rel: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """(C, N) sum over ``samples`` (kept indices) of the bilinear RSRP at centre + rel."""
        if not samples.size:
            return np.zeros((n_cells, n_pos))
        ox, oy = rel[keep[samples], 0] / res, rel[keep[samples], 1] / res
        fx, fy = np.floor(ox).astype(np.int64), np.floor(oy).astype(np.int64)
        tx, ty = ox - fx, oy - fy
        x0, y0 = int(fx.min()), int(fy.min())
        kernel = np.zeros((int(fy.max()) - y0 + 2, int(fx.max()) - x0 + 2))
        for cx, cy, wx, wy in ((0, 0, 1 - tx, 1 - ty), (1, 0, tx, 1 - ty),
                               (0, 1, 1 - tx, ty), (1, 1, tx, ty)):
            np.add.at(kernel, (fy - y0 + cy, fx - x0 + cx), wx * wy)
        ky, kx = kernel.shape
        sub = rsrp_pad[:, pad + y0:pad + y0 + ny + ky - 1, pad + x0:pad + x0 + nx + kx - 1]
        flipped = kernel[::-1, ::-1]
        return np.stack([fftconvolve(sub[c], flipped, mode="valid") for c in range(n_cells)]
                        ).reshape(n_cells, n_pos)

    shape = (n_pos, 8, n_cells, 8)
    reward = np.zeros(shape)
    nxt = np.zeros(shape, dtype=np.int64)
    terminal = np.zeros(shape, dtype=bool)
    lo_shift = -0.5 if robust else 0.0
    for p in range(8):
        for a in range(8):
            rel = model.offsets[p, a]  # (S, 2)
            n_samples = len(rel)
            first_goal = np.full(n_pos, n_samples)
            first_hit = np.full(n_pos, n_samples)
            for k in range(n_samples):
                hit_goal = d_goal_sq(rel[k]) <= goal_radius_sq
                first_goal = np.where((first_goal == n_samples) & hit_goal, k, first_goal)
                first_hit = np.where((first_hit == n_samples) & blocked_at(rel[k]), k, first_hit)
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
            d_after = d_before[ey * nx + ex]  # the reward terms: `reward_terms_batch` below
            p_next = model.end_yaw_index[p, a]
            landing = (ey * nx + ex) * 8 + p_next
            cut = end < n_samples - 1  # cut short: always the exact computation

            # per kept sample: the block start of the bounds, (dy, dx)
            lo = [(math.floor(rel[k, 1] / res + lo_shift), math.floor(rel[k, 0] / res + lo_shift))
                  for k in keep]
            total = footprint_sums(rel, np.arange(n_kept))
            corners_needed = (np.logical_or.reduce(
                [window(unsure, *lo[j]).reshape(n_pos) for j in range(n_kept)]) & ~collided
                if robust else np.zeros(n_pos, dtype=bool))
            if exhaustive and robust:
                corners_needed = ~collided
            early = footprint_sums(rel, np.arange(min(j_fire, n_kept)))

            def along(grid, samples) -> list[np.ndarray]:
                return [window(grid, *lo[j]).reshape(n_pos) for j in samples]

            for s in range(n_cells):
                handovers = np.zeros(n_pos, dtype=np.int64)
                serving_end = np.full(n_pos, s, dtype=np.int64)
                rsrp_sum = total[s].copy()
                exact = cut.copy()
                if s in may_enter:
                    loud = np.logical_or.reduce(along(may_enter[s], range(n_kept)))
                    single = np.zeros(n_pos, dtype=bool)
                    if j_fire < n_kept:
                        # the ready set at the first possible firing sample is known where
                        # every neighbour surely held the condition since the start, or
                        # surely failed it once
                        others = [n for n in range(n_cells) if n != s]
                        sure = np.array([np.logical_and.reduce(
                            along(surely[s, n], range(j_fire + 1))) for n in others])
                        possible = np.array([np.logical_and.reduce(
                            along(maybe[s, n], range(j_fire + 1))) for n in others])
                        n_sure = sure.sum(0)
                        single = ~cut & (n_sure > 0) & (sure | ~possible).all(0)
                        if robust:  # the strongest of several could differ over the cell
                            single &= n_sure == 1
                        target = np.asarray(others)[sure.argmax(0)]
                        tied = np.flatnonzero(single & (n_sure > 1))
                        if tied.size:  # the strongest ready one at that sample
                            at = gather(tied, rel, 0.0, 0.0, np.array([j_fire]))[others, :, 0].T
                            target[tied] = np.asarray(others)[
                                np.argmax(np.where(sure[:, tied].T, at, -np.inf), axis=1)]
                        for n in others:  # and nothing may enter after that handover
                            if n in may_enter and j_fire + 1 < n_kept:
                                noisy = np.logical_or.reduce(
                                    along(may_enter[n], range(j_fire + 1, n_kept)))
                                single &= ~((target == n) & noisy)
                        rows = np.flatnonzero(single)
                        handovers[rows] = 1
                        serving_end[rows] = target[rows]
                        rsrp_sum[rows] = (early[s, rows] + total[target[rows], rows]
                                          - early[target[rows], rows])
                    exact |= loud & ~single
                if exhaustive:
                    exact[:] = True
                n_live = np.maximum(np.searchsorted(keep, end, side="right"), 1)
                # blocked at the start (inside an obstacle: unreachable) takes one sample
                for rows in (np.flatnonzero(exact & (n_live == 1)),
                             np.flatnonzero(exact & (n_live > 1))):
                    if not rows.size:
                        continue
                    n_first = int(n_live[rows].max())
                    live = np.arange(n_first)[None, :] < n_live[rows, None]
                    # the corners only where some sample may enter or not depending on the
                    # start (elsewhere every start sees the same conditions), and not on a
                    # collision (it ends the episode at -100: its handovers change nothing)
                    corner_rows = corners_needed[rows]
                    for i, (sx, sy) in enumerate(starts):
                        if i and not corner_rows.any():
                            break
                        sub = rows if i == 0 else rows[corner_rows]
                        sub_live = live if i == 0 else live[corner_rows]
                        path = gather(sub, rel, sx, sy, np.arange(n_first))
                        ho, after = a3_along_paths(path, s, sub_live, dt_kept[:n_first],
                                                   hys, off, ttt)
                        last = after[np.arange(len(sub)), n_live[sub] - 1]
                        if i == 0:  # the centre: the signal term and the default outcome
                            taken = np.take_along_axis(path, after[None], 0)[0]
                            rsrp_sum[sub] = np.where(sub_live, taken, 0.0).sum(1)
                            handovers[sub], serving_end[sub] = ho, last
                        else:  # a corner: the worst case (more handovers) wins
                            worse = ho > handovers[sub]
                            handovers[sub[worse]] = ho[worse]
                            serving_end[sub[worse]] = last[worse]
                count = np.minimum(np.searchsorted(keep, end, side="right"), n_kept)
                count = np.maximum(count, 1).astype(float)
                terms = reward_terms_batch(distance_before=d_before, distance_after=d_after,
                                           step_length=model.step_length,
                                           reached_goal=reached, collided=collided,
                                           mean_rsrp_dbm=rsrp_sum / count,
                                           handovers=handovers, params=params)
                reward[:, p, s, a] = combine(terms, weights)
                terminal[:, p, s, a] = reached | collided
                nxt[:, p, s, a] = landing * n_cells + serving_end
    return reward, nxt, terminal


def oracle_mdp(layout, radio_map, radio_config, model: DecisionModel,
               weights: RewardWeights = RewardWeights(), params: RewardParams = RewardParams(),
               radio_stride: int = 1, margin: float | None = None, robust: bool = False,
               goal_margin: float | None = None):
    """The discretised MDP itself: ``(reward, next_state, terminal)``, each (n_states, 8),
    states flattened from (iy, ix, heading, serving) in C order. See `solve_oracle`."""
    half_diagonal = layout.resolution / math.sqrt(2.0)
    margin = half_diagonal if margin is None else float(margin)
    goal_margin = half_diagonal if goal_margin is None else float(goal_margin)
    reward, nxt, terminal = _transitions(layout, radio_map, radio_config, model, weights,
                                         params, int(radio_stride), margin, bool(robust),
                                         goal_margin)
    n = reward.shape[0] * 8 * radio_map.n_cells
    # (N, p, s, a) -> (N, p, s) rows, matching next_state = ((cell * 8) + p) * C + s
    return reward.reshape(n, 8), nxt.reshape(n, 8), terminal.reshape(n, 8)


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


class OraclePolicy:
    """The oracle as a policy for a CampNav env (see the module docstring).

    It is privileged by design: it reads the robot's pose, serving cell and A3 timers from
    the env and simulates decisions with `EnvReplica`.

    Args:
        env: the CampNav env (wrapped or not) the policy acts in.
        solution: `solve_oracle` for that env's scenario and reward.
        fortify: on the kinematic env, plan the episode in the replica at its first
            decision and follow the better of the policy's own rollout and A*'s (default
            True). Ignored on other backends.
        depth: exact decisions simulated before the value function takes over (default 2:
            64 + 8 simulated decisions per step).

    Attributes:
        plans: one entry per (re-)plan: ``(own return, A* return, chosen)``, chosen
            ``"oracle"`` or ``"astar"`` (what the fortification did; the own return is
            ``-inf`` when its rollout was cut because it could no longer beat A*).
    """

    def __init__(self, env, solution: OracleSolution, fortify: bool = True, depth: int = 2):
        from camp_mujoco.planners.replica import EnvReplica

        if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
            raise ValueError(f"depth must be an int >= 1, got {depth!r}")
        self.env = env.unwrapped
        self.solution = solution
        self.depth = depth
        goal = self.env.layout.goal
        self._goal = (float(goal.x), float(goal.y))
        self.replica = EnvReplica(env)
        self.fortify = bool(fortify) and self.env.backend_name == "kinematic"
        spec = getattr(env, "spec", None)
        limit = getattr(spec, "max_episode_steps", None) if spec is not None else None
        self.max_episode_steps = int(limit) if limit else None
        self.plans: list[tuple[float, float, str]] = []
        self._plan: list[int] = []
        self._expected: list = []
        self._astar = None

    # ------------------------------------------------------------ lookahead
    def _tail(self, state) -> float:
        return self.solution.value_from_pose(state.x, state.y, state.yaw, state.serving,
                                             self._goal, self.env.step_length)

    def q_values(self, state, depth: int | None = None) -> np.ndarray:
        """(8,) exact reward of each action from a `SimState` plus the best continuation:
        ``depth - 1`` more exact decisions, then the value at the landing pose. Each level
        of the tree is one vectorised call of the task model (8, then 64 decisions)."""
        depth = self.depth if depth is None else depth
        return self._q_level([state], depth)[0]

    def _q_level(self, states: list, depth: int) -> np.ndarray:
        """(len(states), 8) lookahead values of every action from each state."""
        n = len(states)
        rewards, nxt, done = self.replica.step_many([s for s in states for _ in range(8)],
                                                    list(range(8)) * n)
        q = np.array(rewards, dtype=float)
        live = np.flatnonzero(~done)
        if live.size:
            if depth > 1:
                tail = self._q_level([nxt[i] for i in live.tolist()], depth - 1).max(axis=1)
            else:
                tail = np.array([self._tail(nxt[i]) for i in live.tolist()])
            q[live] = q[live] + tail
        return q.reshape(n, 8)

    def action_from(self, state) -> int:
        """The lookahead action from a `SimState` (the first best one on ties)."""
        return int(np.argmax(self.q_values(state)))

    # ----------------------------------------------------------- planning
    def _upper_bound(self, state) -> float:
        """No continuation from ``state`` returns more: the goal reward plus all the
        progress left (the time, signal and handover terms are <= 0)."""
        w, prm = self.env.reward_weights, self.env.reward_params
        d = math.hypot(state.x - self._goal[0], state.y - self._goal[1])
        return w.delay * (prm.goal_reward + d / self.env.step_length)

    def _rollout(self, state, choose, steps: int, beat: float = -np.inf
                 ) -> tuple[float, list[int], list]:
        """Simulate ``choose(state) -> action`` for at most ``steps`` decisions; give up
        (return -inf) once the return can no longer exceed ``beat``."""
        total, actions, states = 0.0, [], []
        for _ in range(steps):
            action = choose(state)
            reward, state, done = self.replica.step(state, action)
            total += reward
            actions.append(action)
            states.append(state)
            if done:
                break
            if total + self._upper_bound(state) < beat:
                return -np.inf, actions, states
        return total, actions, states

    def _astar_action(self, state) -> int:
        if self._astar is None:
            from camp_mujoco.planners.astar import AStarPolicy

            self._astar = AStarPolicy(self.env)
        return self._astar.action_at(state.x, state.y, state.yaw)

    def _replan(self, state) -> None:
        episode = getattr(self.env, "_episode", None) or {}
        done = len(episode.get("actions", ()))
        steps = (self.max_episode_steps - done) if self.max_episode_steps else 1000
        steps = max(int(steps), 1)
        astar = self._rollout(state, self._astar_action, steps)
        own = self._rollout(state, self.action_from, steps, beat=astar[0])
        chosen = own if own[0] >= astar[0] else astar
        self.plans.append((own[0], astar[0], "oracle" if chosen is own else "astar"))
        self._plan, self._expected = list(chosen[1]), [state] + list(chosen[2][:-1])

    @staticmethod
    def _same(a, b) -> bool:
        return (a.serving == b.serving and abs(a.x - b.x) <= 1e-9 and abs(a.y - b.y) <= 1e-9
                and abs(math.remainder(a.yaw - b.yaw, 2 * math.pi)) <= 1e-9
                and all(abs(u - v) <= 1e-9 for u, v in zip(a.timers, b.timers)))

    def __call__(self, obs) -> int:
        state = self.replica.state_of_env()
        if not self.fortify:
            return self.action_from(state)
        if not (self._plan and self._same(state, self._expected[0])):
            self._replan(state)
        self._expected.pop(0)
        return self._plan.pop(0)
