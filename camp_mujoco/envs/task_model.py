"""The CampNav task as one pure, vectorised model: state + action -> next state, reward terms
and flags, for N robots at once.

Every user of the task's dynamics calls this module instead of mirroring it: `CampNavEnv`
(N = 1), `CampNavVectorEnv` (N robots), the oracle's lookahead (`planners.replica`) and,
for its reward and flags, the MuJoCo env (physics gives the path, `TaskModel.step_paths`
does the rest) and the oracle's MDP builder (`reward_terms_batch`).

**State** (`TaskState`, arrays over N robots): pose (x, y, yaw) [m, m, rad] at rest,
simulated time since the episode's start [s], the A3 serving cell and the A3 timers of
every cell [s]. Decisions are rest-to-rest, so nothing else carries over.

**One decision** (`TaskModel.step`), per robot:

1. motion: the kinematic backend's tabulated closed loop (`sim.kinematic.DecisionTable`)
   toward heading ``action * 45 deg``; a path that reaches an occupied cell of the
   inflated grid stops at the tick before (collision; blocked at once: one tick at the
   start pose);
2. goal: the first control tick within the goal tolerance ends the episode there (only
   checked when the goal is within the decision's path length, plus `GOAL_MARGIN_M`);
   the path, its length and the time are cut at that tick, the pose is the motion's end;
3. radio: the RSRP of every cell measured every `RADIO_STRIDE` ticks, ending at the last
   tick of the (cut) path (bilinear `RadioMap.rsrp_along`), the A3 rule on those samples
   (`radio.handover.A3HandoverTracker`, skipped where `a3_quiet_patches` proves that no
   neighbour can meet the entering condition: the timers stop, nothing else happens).
   Along such a quiet path only the serving cell's RSRP is used, so for N robots only it
   is interpolated there (`RadioMap.cell_rsrp_in_patches`; every cell at the last sample
   and along the other paths, whose A3 rule runs in one
   `A3HandoverTracker.update_paths`): the same numbers as interpolating every cell;
4. reward: `reward.reward_terms_batch` from the distance to the goal before and after,
   the flags, the mean serving RSRP over the samples and the handover count.

Per-path radio arrays are padded to a fixed length ``n_samples_max`` (= ceil(T / stride),
75 by default) by repeating the last sample with a time of 0 s, so time-weighted means,
minima and "time below" statistics over them are those of the valid samples; the count of
valid samples is ``path_samples``.

All arithmetic is element-wise over robots (rare branches, such as collisions, goal
arrivals and paths where the A3 rule must run, loop over their robots with the same
per-robot code), so robot i's numbers do not depend on N or on the other robots: a batch
of N equals N single-robot calls bit for bit.

N = 1 (the single env, the training path) is not a batch of one: numpy's per-call cost
would dominate. The same functions take a scalar branch there (`TaskModel.step`'s
common case of a free path away from the goal, `DecisionTable.lookup_one`, the one-robot
`_finish_one`, `reward_terms_batch` on floats, `readout.info_row`): the same operations
in the same order on Python floats, numpy only for the table products and the radio
lookup (the same calls as for N robots), so the numbers stay bit-identical (tested:
tests/envs/test_task_model.py, tests/envs/test_camp_nav_vector.py). Rare cases (a
collision, the goal within reach) run the N-robot code with N = 1.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from camp_mujoco.envs.reward import RewardParams, RewardWeights, combine, reward_terms_batch
from camp_mujoco.radio.handover import NOT_HELD, A3HandoverTracker, a3_quiet_patches
from camp_mujoco.radio.derived import SHANNON_ALPHA, SINR_MIN_DB
from camp_mujoco.radio.link import noise_per_re_dbm, serving_link_at_point
from camp_mujoco.robot.params import RobotParams
from camp_mujoco.sim import KINEMATIC_LAG
from camp_mujoco.sim.kinematic import DecisionTable

__all__ = ["TaskModel", "TaskState", "StepOutcome", "HEADINGS_RAD", "RADIO_STRIDE",
           "GOAL_MARGIN_M"]

#: Action ``a`` drives toward heading ``a * 45 deg``, counter-clockwise from east.
HEADINGS_RAD = np.arange(8) * (math.pi / 4)
_HEADINGS = HEADINGS_RAD.tolist()
_XY_ROWS = np.arange(2)[None, :, None]  # the x and y rows of (N, 2, T) positions
_new = tuple.__new__

#: The radio is measured every RADIO_STRIDE control ticks (2 ticks = 40 ms at 50 Hz, a
#: typical NR L1 measurement period); the A3 time-to-trigger is counted on these samples.
RADIO_STRIDE = 2

#: Up to this many robots `TaskModel.reset` looks the radio up on Python floats.
_FEW = 8

#: Rounding allowance [m] of the goal pre-check (a path no longer than the distance to the
#: goal minus the tolerance minus this is not checked tick by tick).
GOAL_MARGIN_M = 1e-9



def _libm(fn, x: np.ndarray) -> np.ndarray:
    """``fn(x)`` element by element over a float array, ``fn`` a `math` function: the C
    library's, as Python's float code calls it (numpy's SIMD ``log10`` / ``log2`` round
    differently). ``map`` over a list is the cheapest way to call it."""
    values = x.tolist() if x.ndim == 1 else x.ravel().tolist()
    out = np.fromiter(map(fn, values), dtype=float, count=len(values))
    return out if x.ndim == 1 else out.reshape(x.shape)


class TaskState(NamedTuple):
    """The state of N robots, every field an array over robots.

    Attributes:
        x, y: (N,) position [m]. yaw: (N,) heading [rad] in [-pi, pi].
        time_s: (N,) simulated time since the episode's start [s].
        serving: (N,) int A3 serving cell. timers: (N, C) A3 timers [s]
            (`radio.handover.NOT_HELD` where the entering condition did not hold).
    """

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    time_s: np.ndarray
    serving: np.ndarray
    timers: np.ndarray

    def row(self, i: int) -> "TaskState":
        """Robot ``i`` as a state of N = 1 (copies)."""
        return TaskState(*(np.array(v[i:i + 1]) for v in self))


class StepOutcome(NamedTuple):
    """What one decision did, per robot (arrays over N robots).

    Attributes:
        reward: (N,) weighted reward (eq. 4.2).
        delay, signal, handover: (N,) unweighted reward terms.
        reached, collided: (N,) bool; ``collided`` is False when the goal was reached.
        handovers: (N,) int A3 handovers during the decision.
        distance_m: (N,) path length of the decision, cut at the goal [m].
        rsrp_dbm: (N, C) RSRP of every cell at the last radio sample [dBm].
        path_serving_rsrp_dbm: (N, S) serving RSRP at each radio sample [dBm], padded.
        path_dt_s: (N, S) time each sample stands for [s] (0 in the padding).
        path_samples: (N,) int number of valid samples (the rest is padding).
        paths: per-tick positions (T_i, 2) [m] of each robot's (cut) path, or None.
    """

    reward: np.ndarray
    delay: np.ndarray
    signal: np.ndarray
    handover: np.ndarray
    reached: np.ndarray
    collided: np.ndarray
    handovers: np.ndarray
    distance_m: np.ndarray
    rsrp_dbm: np.ndarray
    path_serving_rsrp_dbm: np.ndarray
    path_dt_s: np.ndarray
    path_samples: np.ndarray
    paths: list | None


class TaskModel:
    """The CampNav task on one scenario, for any number of robots. Holds read-only tables
    only (occupancy, decision table, radio map, A3 quiet patches); every method is a pure
    function of its arguments (the decision table fills lazily, a cache).

    Args:
        scenario: a `camp_mujoco.scenario.Scenario`.
        step_length: target distance of one decision [m].
        reward_weights, reward_params: the reward (eq. 4.2) and its constants.
        robot_params: robot limits and tracker timing (default `RobotParams()`).
        lag_v_s, lag_omega_s: plant lags of the kinematic motion [s] (default: the
            identified `camp_mujoco.sim.KINEMATIC_LAG`).
    """

    def __init__(self, scenario, *, step_length: float = 1.0,
                 reward_weights: RewardWeights = RewardWeights(),
                 reward_params: RewardParams = RewardParams(),
                 robot_params: RobotParams | None = None,
                 lag_v_s: float = KINEMATIC_LAG["lag_v_s"],
                 lag_omega_s: float = KINEMATIC_LAG["lag_omega_s"]) -> None:
        self.scenario = scenario
        self.layout = scenario.layout
        self.radio_map = scenario.radio_map
        self.step_length = float(step_length)
        self.reward_weights = reward_weights
        self.reward_params = reward_params
        self.robot_params = RobotParams() if robot_params is None else robot_params
        goal = self.layout.goal
        self._goal = (float(goal.x), float(goal.y), float(goal.tolerance))
        radio = scenario.radio_config
        stations = scenario.base_stations
        self.n_cells = self.radio_map.n_cells
        self.cell_names = np.array(self.radio_map.cell_names, dtype=object)
        self.cell_name_list = list(self.radio_map.cell_names)
        self.noise_dbm = noise_per_re_dbm(stations, radio.noise_figure_db)
        # throughput scales with the occupied bandwidth 12 N_PRB SCS, capped at the
        # scenario's spectral efficiency (radio.link)
        self.bandwidth_mhz = np.array([s.occupied_bandwidth_mhz for s in stations], dtype=float)
        self.max_spectral_efficiency = float(radio.max_spectral_efficiency)
        self._noise_lin = np.array([10.0 ** (v / 10.0) for v in self.noise_dbm.tolist()])
        self._tracker = A3HandoverTracker(radio.hysteresis_db, radio.a3_offset_db,
                                          radio.time_to_trigger_s, self.n_cells)
        # (C, ny * nx): bilinear patches where, with that cell serving, the A3 entering
        # condition may hold (the complement of a3_quiet_patches)
        self._a3_loud = ~a3_quiet_patches(self.radio_map.rsrp_dbm, radio.hysteresis_db,
                                          radio.a3_offset_db)
        self._n_patches = self._a3_loud.shape[1]
        self._a3_loud_flat = self._a3_loud.reshape(-1)
        self._a3_loud_rows = list(self._a3_loud)
        n = self.robot_params.ticks_per_decision
        self.n_samples_max = -(-n // RADIO_STRIDE)
        self._sample_ticks = np.arange((n - 1) % RADIO_STRIDE, n, RADIO_STRIDE)
        self.table = DecisionTable(self.layout, self.robot_params, self.step_length,
                                   lag_v_s, lag_omega_s, sample_ticks=self._sample_ticks)
        # one robot (the single env): the same numbers with fewer numpy calls
        self._sample_slice = slice(int(self._sample_ticks[0]), n, RADIO_STRIDE)
        self._sample_times = self.table.tick_times[self._sample_ticks]
        self._last_tick = np.array([n - 1])
        self._row0 = np.zeros(1, dtype=np.intp)
        self._stopped = np.full((1, self.n_cells), NOT_HELD)  # copied, never written

    # ------------------------------------------------------------------ reset
    def reset(self, x, y, yaw) -> tuple[TaskState, np.ndarray]:
        """Robots at rest at validated poses (N,) each: the state (time 0, timers stopped, the
        strongest cell serving) and the RSRP of every cell there (N, C) [dBm]."""
        x, y, yaw = (np.asarray(v, dtype=float).reshape(-1) for v in (x, y, yaw))
        if len(x) <= _FEW:  # a few robots (a reset): the same numbers on Python floats
            rows = self.radio_map.rsrp_points(x.tolist(), y.tolist())
            rsrp = np.array(rows).reshape(len(x), self.n_cells)
            # max's first of equal maxima, as argmax
            serving = np.array([max(range(len(r)), key=r.__getitem__) for r in rows],
                               dtype=np.intp)
        else:
            rsrp = self._rsrp(x, y).T  # (N, C)
            serving = np.argmax(rsrp, axis=1)
        return TaskState(x.copy(), y.copy(), yaw.copy(), np.zeros(len(x)), serving,
                         np.full((len(x), self.n_cells), NOT_HELD)), rsrp

    def _rsrp(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(C, M) RSRP of every cell at M points (x, y) (M,) each [m] [dBm]."""
        return self.radio_map.rsrp_along(np.stack([x, y]))[0]

    # ------------------------------------------------------------------- step
    def step(self, state: TaskState, actions, want_paths: bool = False
             ) -> tuple[TaskState, StepOutcome]:
        """One kinematic decision of every robot: ``actions`` (N,) ints in [0, 7].

        ``want_paths`` also returns each robot's per-tick positions (for trails)."""
        a = np.asarray(actions)
        n = len(state.x)
        if a.shape != (n,) or a.dtype.kind not in "iu" or (n and not (
                0 <= a.item(0) < 8 if n == 1 else 0 <= a.min() and a.max() < 8)):
            raise ValueError(f"actions must be {n} ints in [0, 7], got {actions!r}")
        x0, y0, yaw0, t0 = state.x, state.y, state.yaw, state.time_s
        if n == 1:
            # one robot (the single env): the same numbers element by element on Python
            # floats; when it does not collide and does not come near the goal (the common
            # case) the steps are done here, otherwise below as for N robots
            x0f, y0f = x0.item(0), y0.item(0)
            dec = self.table.lookup_one(x0f, y0f, yaw0.item(0), _HEADINGS[a.item(0)],
                                        x0, y0, yaw0)
            gx, gy, tol = self._goal
            full_xy, free = None, True
            if dec.one[2]:  # the path may reach an occupied cell: the same test as below
                _, hit, full_xy = dec.first_hits(self._row0)
                free = not hit.item(0)
            if free:
                yaw_end, length = dec.yaw_length_at(self._last_tick)
                d_before = float(np.hypot(gx - x0f, gy - y0f))
                if d_before - length.item(0) > tol + GOAL_MARGIN_M:
                    if want_paths:
                        if full_xy is None:
                            full_xy = dec.xy(None)
                        sxy, paths = full_xy[:, :, self._sample_slice], [full_xy[0].T]
                    else:
                        sxy, paths = dec.sample_xy(), None
                    x_end, y_end = sxy[0, :, -1].tolist()
                    st = self._sample_times + t0.item(0)
                    return self._finish_one(state, x_end, y_end, yaw_end, sxy, st[None],
                                            self.n_samples_max, d_before,
                                            float(np.hypot(gx - x_end, gy - y_end)), False,
                                            False, length, paths)
            dec.check, dec.wrap = np.array([dec.one[2]]), np.array([dec.one[3]])
        else:
            dec = self.table.lookup(x0, y0, yaw0, HEADINGS_RAD[a])
        last = self.table.n_ticks - 1
        n_ticks = np.empty(n, dtype=np.intp)
        n_ticks.fill(last + 1)
        collided = np.zeros(n, dtype=bool)
        rows = dec.check.nonzero()[0]
        hit_rows = rows[:0]
        if rows.size:
            first, hit, check_xy = dec.first_hits(rows)
            hit_rows, hit_xy = rows[hit], check_xy[hit]  # (h, 2, T)
            n_ticks[hit_rows] = first[hit]
            collided[hit_rows] = True
        blocked = collided & (n_ticks == 0)
        end_tick = np.maximum(n_ticks - 1, 0)
        yaw_end, length = dec.yaw_length_at(end_tick)
        if blocked.any():  # one sample at rest at the start pose
            n_ticks[blocked] = 1
            length[blocked] = 0.0
            yaw_end[blocked] = np.where(dec.wrap[blocked],
                                        np.remainder(yaw0[blocked] + math.pi, 2 * math.pi)
                                        - math.pi, yaw0[blocked])
        gx, gy, tol = self._goal
        d_before = np.hypot(gx - x0, gy - y0)
        near = d_before - length <= tol + GOAL_MARGIN_M
        if want_paths:  # every tick, and the radio samples among them
            full_xy = dec.xy(np.arange(n))
            sxy = full_xy[:, :, self._sample_ticks]
        else:
            sxy = dec.sample_xy()  # (N, 2, S): the full path's radio samples
        sx, sy = sxy[:, 0], sxy[:, 1]
        tick_times = self.table.tick_times
        st = self._sample_times + t0[:, None]
        x_end, y_end = sx[:, -1].copy(), sy[:, -1].copy()
        n_samples = np.empty(n, dtype=np.intp)
        n_samples.fill(len(self._sample_ticks))
        reached = np.zeros(n, dtype=bool)
        distance = length.copy()
        goal_hits = []  # (robot, distance to the goal [m]) of the robots that reached it
        paths = [None] * n if want_paths else None
        # collisions away from the goal: the cut paths' samples, all robots at once
        keep = ~near[hit_rows]
        if keep.any():
            cr, cxy = hit_rows[keep], hit_xy[keep]
            m = n_ticks[cr]
            idx = np.minimum((m - 1)[:, None] % RADIO_STRIDE
                             + RADIO_STRIDE * np.arange(sx.shape[1]), (m - 1)[:, None])
            lin = np.arange(len(cr))
            sxy[cr] = cxy[lin[:, None, None], _XY_ROWS, idx[:, None, :]]  # (h, 2, S)
            st[cr] = tick_times[idx] + t0[cr, None]
            x_end[cr], y_end[cr] = cxy[lin, 0, m - 1], cxy[lin, 1, m - 1]
            stuck = blocked[cr]
            if stuck.any():  # at the start pose
                sb = cr[stuck]
                sx[sb], sy[sb] = x0[sb, None], y0[sb, None]
                x_end[sb], y_end[sb] = x0[sb], y0[sb]
            n_samples[cr] = -(-m // RADIO_STRIDE)
            if want_paths:
                for j, i in enumerate(cr.tolist()):
                    paths[i] = (np.array([[x0[i], y0[i]]]) if blocked[i]
                                else cxy[j, :, :m[j]].T)
        # near the goal: the tick-by-tick goal test, robot by robot
        for i in near.nonzero()[0].tolist():
            m = int(n_ticks[i])
            if blocked[i]:
                path = np.array([[x0[i], y0[i]]])
            else:
                path = dec.xy(np.array([i]), m)[0].T
            x_end[i], y_end[i] = path[-1]
            times = tick_times[:m] + t0[i]
            path, times, reached[i], cut_distance, d_hit = self._cut_at_goal(
                path, times, x0[i], y0[i], d_before[i], length[i])
            if reached[i]:
                distance[i] = cut_distance
                goal_hits.append((i, d_hit))
            n_samples[i] = self._fill_samples(path, times, sx[i], sy[i], st[i])
            if want_paths:
                paths[i] = path
        d_after = np.hypot(gx - x_end, gy - y_end)
        for i, d_hit in goal_hits:  # the distance at the tick that reached the goal
            d_after[i] = d_hit
        if want_paths:
            for i in range(n):
                if paths[i] is None:
                    paths[i] = full_xy[i].T
        collided &= ~reached
        nxt = (x_end, y_end, yaw_end)
        return self._finish(state, nxt, sxy, st, n_samples, d_before, d_after, reached,
                            collided, distance, paths)

    def step_paths(self, state: TaskState, paths: Sequence[np.ndarray],
                   times: Sequence[np.ndarray], collided, distance_m, poses
                   ) -> tuple[TaskState, StepOutcome]:
        """One decision whose motion came from elsewhere (the MuJoCo physics): per robot
        the per-tick positions (T_i, 2) [m], their times since the episode's start (T_i,)
        [s], whether it collided, its path length [m] and its end pose (x, y, yaw). The
        goal test, radio, A3 rule and reward are those of `step`."""
        n = len(state.x)
        s_max = self.n_samples_max
        sxy, st = np.empty((n, 2, s_max)), np.empty((n, s_max))
        sx, sy = sxy[:, 0], sxy[:, 1]
        n_samples = np.empty(n, dtype=int)
        reached = np.zeros(n, dtype=bool)
        distance = np.asarray(distance_m, dtype=float).copy()
        gx, gy, tol = self._goal
        d_before = np.hypot(gx - state.x, gy - state.y)
        d_after = np.empty(n)
        poses = np.asarray(poses, dtype=float).reshape(n, 3)
        cut_paths = []
        for i in range(n):
            path = np.asarray(paths[i], dtype=float)
            tick_times = np.asarray(times[i], dtype=float)
            if len(path) > RADIO_STRIDE * s_max:
                raise ValueError(f"a path of {len(path)} ticks is longer than a decision "
                                 f"({self.table.n_ticks} ticks)")
            path, tick_times, reached[i], cut_distance, d_hit = self._cut_at_goal(
                path, tick_times, state.x[i], state.y[i], d_before[i], distance[i])
            if reached[i]:
                distance[i], d_after[i] = cut_distance, d_hit
            else:
                d_after[i] = math.hypot(gx - poses[i, 0], gy - poses[i, 1])
            n_samples[i] = self._fill_samples(path, tick_times, sx[i], sy[i], st[i])
            cut_paths.append(path)
        hit = np.asarray(collided, dtype=bool) & ~reached
        nxt = (poses[:, 0].copy(), poses[:, 1].copy(), poses[:, 2].copy())
        # the physics' path length is not proven to bound its samples' distances: clamp
        return self._finish(state, nxt, sxy, st, n_samples, d_before, d_after, reached,
                            hit, distance, cut_paths, within_length=False)

    # ---------------------------------------------------------------- helpers
    def _cut_at_goal(self, path, times, x0, y0, d_before, length):
        """The first tick of ``path`` (T, 2) within the goal tolerance: returns (path and
        times cut there, reached, the cut path's length [m], its distance to the goal [m]);
        unchanged (and nan, nan) when no tick is. No tick is farther than ``length`` from
        the start, so when ``d_before - length`` clears the tolerance nothing is checked."""
        gx, gy, tol = self._goal
        if d_before - length > tol + GOAL_MARGIN_M:
            return path, times, False, math.nan, math.nan
        to_goal = np.hypot(path[:, 0] - gx, path[:, 1] - gy)
        hits = np.flatnonzero(to_goal <= tol)
        if not hits.size:
            return path, times, False, math.nan, math.nan
        hit = int(hits[0])
        path, times = path[:hit + 1], times[:hit + 1]
        steps = np.diff(np.vstack([[x0, y0], path]), axis=0)
        return path, times, True, float(np.hypot(steps[:, 0], steps[:, 1]).sum()), \
            float(to_goal[hit])

    def _fill_samples(self, path, times, sx, sy, st) -> int:
        """Write the radio samples of one path (every `RADIO_STRIDE` ticks, ending at the
        last) into the rows ``sx, sy, st`` (S,), padded with the last; returns their count."""
        first = (len(path) - 1) % RADIO_STRIDE
        k = len(range(first, len(path), RADIO_STRIDE))
        sx[:k], sy[:k] = path[first::RADIO_STRIDE, 0], path[first::RADIO_STRIDE, 1]
        st[:k] = times[first::RADIO_STRIDE]
        sx[k:], sy[k:], st[k:] = sx[k - 1], sy[k - 1], st[k - 1]
        return k

    def _finish(self, state, nxt, sxy, st, n_samples, d_before, d_after, reached,
                collided, distance, paths, within_length: bool = True
                ) -> tuple[TaskState, StepOutcome]:
        """Radio, A3 rule and reward from the radio samples (N, 2, S) [m] of every robot
        at times ``st`` (N, S) [s]. ``within_length``: every sample lies within
        ``distance`` of its robot's start (true of the table's paths), which lets the
        radio lookup skip a no-op edge clamp.

        The serving cell's RSRP is interpolated at every sample, every cell's only at the
        last sample and along the paths where the A3 rule must run (some sample in a patch
        where a neighbour may meet the entering condition): elsewhere the other cells'
        values are not used (the same numbers as interpolating every cell everywhere)."""
        n, _, s_max = sxy.shape
        if n == 1:
            return self._finish_one(state, float(nxt[0][0]), float(nxt[1][0]), nxt[2], sxy, st,
                                    int(n_samples[0]), float(d_before[0]), float(d_after[0]),
                                    bool(reached[0]), bool(collided[0]), distance, paths)
        dt = np.empty(st.shape)
        # every sample's difference to the one before, in one pass over the flat rows; the
        # first of each row (the difference to the previous row's last) is then replaced
        flat_st, flat_dt = st.reshape(-1), dt.reshape(-1)
        np.subtract(flat_st[1:], flat_st[:-1], out=flat_dt[1:])
        np.subtract(st[:, 0], state.time_s, out=dt[:, 0])
        radio_map = self.radio_map
        serving = state.serving
        # (N, S) flat (serving cell, patch) index of every sample and (2, N, S) fractions:
        # the serving cell's RSRP and the A3 quiet test read the same index
        cell_patch, t = radio_map.bilinear_patches(
            sxy.transpose(1, 0, 2), (state.x, state.y, distance) if within_length else None,
            cells=serving[:, None])
        path_rsrp = radio_map.cell_rsrp_in_patches(cell_patch, t)
        rows = np.arange(n)
        end = n_samples - 1
        offset = serving * self._n_patches
        rsrp_end = radio_map.rsrp_in_patches(cell_patch[rows, end] - offset,
                                             t[:, rows, end])  # (C, N)
        new_serving = serving.copy()
        timers = np.full(state.timers.shape, NOT_HELD)
        handovers = np.zeros(n, dtype=int)
        loud = self._a3_loud_flat.take(cell_patch).any(axis=1).nonzero()[0]
        if loud.size:  # every cell's RSRP along the paths where the A3 rule must run
            patch = (cell_patch[loud] - offset[loud, None]).reshape(-1)
            rsrp = radio_map.rsrp_in_patches(patch, t[:, loud].reshape(2, -1)).reshape(
                self.n_cells, loud.size, s_max)
            ho, after, new_serving[loud], timers[loud] = self._tracker.update_paths(
                rsrp, dt[loud], n_samples[loud], serving[loud], state.timers[loud])
            handovers[loud] = ho
            moved = ho.nonzero()[0]  # the serving cell changed along these paths
            if moved.size:
                path_rsrp[loud[moved]] = rsrp[after[moved], moved[:, None], np.arange(s_max)]
        total = path_rsrp.sum(axis=1)
        cut = (n_samples < s_max).nonzero()[0]
        if cut.size:  # the padding does not count
            valid = np.arange(s_max)[None, :] < n_samples[cut, None]
            total[cut] = np.where(valid, path_rsrp[cut], 0.0).sum(axis=1)
        mean_rsrp = total / n_samples
        terms = reward_terms_batch(distance_before=d_before, distance_after=d_after,
                                   step_length=self.step_length, reached_goal=reached,
                                   collided=collided, mean_rsrp_dbm=mean_rsrp,
                                   handovers=handovers, params=self.reward_params)
        reward = combine(terms, self.reward_weights)
        time_s = st[rows, end]
        x, y, yaw = nxt
        next_state = TaskState(x, y, yaw, time_s, new_serving, timers)
        outcome = StepOutcome(reward, terms["delay"], terms["signal"], terms["handover"],
                              reached, collided, handovers, distance,
                              np.ascontiguousarray(rsrp_end.T), path_rsrp, dt,
                              n_samples, paths)
        return next_state, outcome

    def _finish_one(self, state, x_end: float, y_end: float, yaw_end, sxy, st, k: int,
                    d_before: float, d_after: float, reached: bool, collided: bool, distance,
                    paths) -> tuple[TaskState, StepOutcome]:
        """`_finish` of one robot: its steps in the same order on the same numbers, the
        scalars as Python floats (the radio lookup, the A3 rule and the reward are the same
        functions; tests/envs/test_task_model.py checks N robots against N single calls).
        ``k`` is the count of valid samples, ``yaw_end`` and ``distance`` are (1,)."""
        s_max = sxy.shape[2]
        dt = np.empty(st.shape)
        np.subtract(st[:, 1:], st[:, :-1], out=dt[:, 1:])
        dt[0, 0] = st[0, 0] - state.time_s.item(0)
        # every sample lies within the path length of the start
        rsrp, patch = self.radio_map.rsrp_along(
            sxy[0], (state.x.item(0), state.y.item(0), distance.item(0)))
        serving = state.serving.item(0)
        path_rsrp = rsrp[serving:serving + 1]  # (1, S), a view until a handover writes it
        handovers = 0
        if np.count_nonzero(self._a3_loud_rows[serving].take(patch)):
            tracker = self._tracker
            tracker.serving = serving
            tracker.timers_s = np.array(state.timers[0], dtype=float)
            tracker.n_handovers = 0
            handovers, after = tracker.update_path(rsrp[:, :k].T, dt[0, :k])
            if handovers:
                path_rsrp = path_rsrp.copy()
                path_rsrp[0, :k] = rsrp[after, np.arange(k)]
                path_rsrp[0, k:] = path_rsrp[0, k - 1]
            new_serving, timers = np.array([tracker.serving]), tracker.timers_s[None].copy()
        else:
            new_serving, timers = state.serving.copy(), self._stopped.copy()
        if k < s_max:  # the padding does not count
            total = np.where(np.arange(s_max) < k, path_rsrp, 0.0).sum(axis=1)
        else:  # ndarray.sum's reduction, without its Python wrapper
            total = np.add.reduce(path_rsrp, axis=1)
        terms = reward_terms_batch(distance_before=d_before, distance_after=d_after,
                                   step_length=self.step_length, reached_goal=reached,
                                   collided=collided, mean_rsrp_dbm=total.item(0) / k,
                                   handovers=handovers, params=self.reward_params)
        reward = combine(terms, self.reward_weights)
        values = np.array([reward, terms["delay"], terms["signal"], terms["handover"], x_end,
                           y_end])
        flags = np.array([reached, collided])
        counts = np.array([handovers, k])
        # tuple.__new__: the NamedTuples without their keyword-handling constructor
        next_state = _new(TaskState, (values[4:5], values[5:6], yaw_end, st[:, k - 1],
                                      new_serving, timers))
        # rsrp_dbm a copy: the path arrays (views of rsrp) may be handed out and written
        outcome = _new(StepOutcome, (values[0:1], values[1:2], values[2:3], values[3:4],
                                     flags[:1], flags[1:], counts[:1], distance,
                                     rsrp[:, k - 1][None].copy(), path_rsrp, dt, counts[1:],
                                     paths))
        return next_state, outcome

    # ------------------------------------------------------------- observing
    def link(self, rsrp_dbm: np.ndarray, serving: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """SINR [dB] and throughput [Mbit/s] (N,) of the serving cells (N,) given every
        cell's RSRP (N, C) [dBm]: `radio.link.serving_link_at_point` for N robots, with
        the same C library calls (``pow``, ``log10``, ``log2``) and the same order of
        operations, so bit-identical to it (numpy's SIMD ``power`` / ``log10`` / ``log2``
        differ from libm in the last bit; tested in tests/envs/test_task_model.py)."""
        r = np.asarray(rsrp_dbm, dtype=float)
        serving = np.asarray(serving)
        if len(r) == 1:  # the radio's own scalar function (the same numbers)
            sinr_db, rate = self.link_at(r[0], int(serving[0]))
            return np.array([sinr_db]), np.array([rate])
        # float_power's float64 loop is the C library's pow, which Python's ``**`` calls
        # (numpy's SIMD ``power`` rounds differently)
        lin = np.float_power(10.0, r / 10.0)  # (N, C)
        rows = np.arange(len(r))
        signal = lin[rows, serving]
        total = lin[:, 0] + lin[:, 1] if lin.shape[1] > 1 else lin[:, 0].copy()
        for c in range(2, lin.shape[1]):  # left to right, as Python's sum
            total += lin[:, c]
        interference = np.maximum(total - signal, 0.0)
        sinr = signal / (interference + self._noise_lin[serving])
        sinr_db = 10.0 * _libm(math.log10, sinr)
        se = np.minimum(SHANNON_ALPHA * _libm(math.log2, 1.0 + sinr),
                        self.max_spectral_efficiency)
        rate = np.where(sinr_db < SINR_MIN_DB, 0.0, se * self.bandwidth_mhz[serving])
        return sinr_db, rate

    def link_at(self, rsrp_dbm: np.ndarray, serving: int) -> tuple[float, float]:
        """`link` of one robot, every cell's RSRP (C,) [dBm]: (SINR [dB], throughput
        [Mbit/s]) as Python floats (`radio.link.serving_link_at_point`)."""
        return serving_link_at_point(rsrp_dbm, serving, self.noise_dbm, self.bandwidth_mhz,
                                     self.max_spectral_efficiency)

    def goal_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) distance of positions (N,) to the goal centre [m]."""
        gx, gy, _ = self._goal
        return np.hypot(gx - x, gy - y)

    def goal_distance_at(self, x: float, y: float) -> float:
        """`goal_distance` of one position (the same numpy hypot), a Python float."""
        gx, gy, _ = self._goal
        return float(np.hypot(gx - x, gy - y))
