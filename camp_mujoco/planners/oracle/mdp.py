"""The oracle's discretised MDP: states (grid cell, settled heading, serving cell), the 8
headings as actions, the env's reward per transition (see the package docstring)."""

from __future__ import annotations

import math

import numpy as np

from camp_mujoco.envs.reward import RewardParams, RewardWeights, combine, reward_terms_batch
from camp_mujoco.planners.decision_model import DecisionModel
from camp_mujoco.radio.handover import a3_along_paths

__all__ = ["oracle_mdp"]

_EPS = 1e-9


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
