"""Kinematic backend: the exact closed loop (shared tracker + identified lags + unicycle),
tabulated, with collisions on the inflated occupancy grid.

**Plant.** Each control tick the tracker's clamped wheel command, read back as body
velocities ``(v, omega)``, passes through first-order lags (time constants identified from
the MuJoCo closed loop, ``lag_v_s`` / ``lag_omega_s``; 0 = none) and is integrated exactly
for one tick (midpoint heading).

**Rest-to-rest.** Every decision starts with tracker and plant at *exact* zero velocity
(the small residual speed the lags leave at the end of the previous decision, ~0.01 m/s at
most, is dropped). The response of a decision therefore depends only on the heading error
``e0 = wrap(heading - yaw)`` at its start and on the step length: the path relative to the
start pose is a pure function of ``(params, step_length, lags, e0)``.

**Table (default).** For bin centres ``e_k = k * 0.5 deg`` (``k = -360 .. 360``; bin 360
is evaluated just below +180 deg, the limit from the side that wraps to it) the exact
closed loop is run once from rest at yaw 0 with heading ``e_k`` and its per-tick body-frame
path, yaw, speed, yaw rate, ``v_ref``, ``omega_ref`` and cumulative path length are stored
in a module-level cache keyed by ``(params, step_length, lag_v_s, lag_omega_s, k)``:
entries are computed lazily on first use and shared by every backend of the process; each
is a pure function of its key, so results never depend on history. A decision
interpolates linearly between the two bins around ``e0`` (all columns, angles too), rotates
by the start yaw and translates. `warm_up` fills the whole table (721 closed loops). The
interpolated path agrees with the exact loop to well under 1 mm / 0.05 deg (tested);
``distance_m`` is the interpolated cumulative path length.

**Exact** (``exact=True``): the per-tick Python loop itself (same tracker, same lags, same
integrator), ~100x slower; kept as the reference the table is tested against.

**Collision.** The robot centre at the end of each tick is looked up in the inflated
occupancy grid (``layout.occupancy()``: cells whose centre a disc of
``layout.robot_radius`` there would collide at). At the first occupied tick the decision
stops at the previous (free) tick and the robot is at rest there; blocked at the first
tick, one sample at the start pose. Positions beyond the first occupied tick are never
used (the grid border is occupied, so a path leaves the grid only after a hit).
"""

from __future__ import annotations

import math

import numpy as np

from camp_mujoco.robot.tracker import HeadingTracker, wrap_angle
from camp_mujoco.sim.base import Backend, DecisionResult

__all__ = ["KinematicBackend", "DecisionTable", "Decisions", "closed_loop", "table_pair",
           "BIN_RAD", "TABLE_HALF_BINS", "clear_table"]

BIN_RAD = math.radians(0.5)  #: table bin width [rad]
TABLE_HALF_BINS = 360  #: bins k = -360 .. 360 cover [-180, 180] deg
_ROWS = 8  # x, y, yaw (relative, continuous), v, omega, v_ref, omega_ref, cumulative length
_TWO_PI = 2.0 * math.pi

_TABLE: dict[tuple, np.ndarray] = {}  # (params, step, lag_v, lag_w, k) -> (8, T)
_PAIRS: dict[tuple, np.ndarray] = {}  # same key -> (18, T) [A_k; A_{k+1} - A_k; 1; t]


def clear_table() -> None:
    """Drop every cached table entry (only useful to measure warm-up)."""
    _TABLE.clear()
    _PAIRS.clear()


def _gain(dt: float, lag: float) -> float:
    return 1.0 if lag == 0 else 1.0 - math.exp(-dt / lag)


def closed_loop(tracker: HeadingTracker, lag_v_s: float, lag_omega_s: float, heading: float,
                step: float, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """The exact closed loop of one decision from rest at pose (x, y, yaw): (8, T) rows
    x, y, yaw (continuous, not wrapped), v, omega, v_ref, omega_ref, cumulative path length
    [m] at the end of each tick. ``tracker`` is reset and started from rest."""
    p = tracker.params
    n, dt = p.ticks_per_decision, p.control_dt
    kv, kw = _gain(dt, lag_v_s), _gain(dt, lag_omega_s)
    tracker.reset()
    tracker.start_decision(heading, step)
    tick = tracker.tick
    duration = p.decision_duration_s
    v = w = dist = length = 0.0
    out = np.empty((n, _ROWS))
    for k in range(n):
        cmd = tick(yaw, w, dist, duration - k * dt)
        v += kv * (cmd.v - v)
        w += kw * (cmd.omega - w)
        h = yaw + 0.5 * w * dt
        dx = v * dt * math.cos(h)
        dy = v * dt * math.sin(h)
        x += dx
        y += dy
        yaw += w * dt
        dist += abs(v) * dt
        length += math.hypot(dx, dy)
        out[k] = (x, y, yaw, v, w, cmd.v_ref, cmd.omega_ref, length)
    return np.ascontiguousarray(out.T)


def _entry(params, step: float, lag_v: float, lag_w: float, k: int) -> np.ndarray:
    key = (params, step, lag_v, lag_w, k)
    a = _TABLE.get(key)
    if a is None:
        e_k = k * BIN_RAD if k < TABLE_HALF_BINS else math.pi - 1e-12
        a = closed_loop(HeadingTracker(params), lag_v, lag_w, e_k, step)
        a.setflags(write=False)
        _TABLE[key] = a
    return a


def table_pair(params, step: float, lag_v: float, lag_w: float, k: int) -> np.ndarray:
    """Bin [e_k, e_{k+1}) stacked for one matrix product: (18, T) rows A_k (8),
    A_{k+1} - A_k (8), ones, tick times since the decision start (cached)."""
    key = (params, step, lag_v, lag_w, k)
    pair = _PAIRS.get(key)
    if pair is None:
        a = _entry(params, step, lag_v, lag_w, k)
        b = _entry(params, step, lag_v, lag_w, k + 1)
        n = a.shape[1]
        t = params.control_dt * np.arange(1, n + 1)
        pair = np.ascontiguousarray(np.vstack([a, b - a, np.ones(n), t]))
        pair.setflags(write=False)
        _PAIRS[key] = pair
    return pair


class KinematicBackend(Backend):
    """Fast backend for training. Options: ``lag_v_s``, ``lag_omega_s`` [s] (default 0;
    `make_backend` passes the identified `camp_mujoco.sim.KINEMATIC_LAG`), ``exact``
    (False: tabulated closed loop; True: the per-tick loop)."""

    name = "kinematic"

    def __init__(self, layout, params=None, seed=None, *, lag_v_s: float = 0.0,
                 lag_omega_s: float = 0.0, exact: bool = False) -> None:
        super().__init__(layout, params, seed)
        for key, val in (("lag_v_s", lag_v_s), ("lag_omega_s", lag_omega_s)):
            if not math.isfinite(val) or val < 0:
                raise ValueError(f"{key} must be a finite number >= 0, got {val!r}")
        self.lag_v_s, self.lag_omega_s = float(lag_v_s), float(lag_omega_s)
        self.exact = bool(exact)
        p = self.params
        occ = layout.occupancy(inflate=True)
        self._inv_res = inv = 1.0 / layout.resolution
        # pad with occupied cells farther than one decision can travel, so grid indices
        # of any tick are in range without a bounds check
        self._pad = pad = int(math.ceil(p.max_speed * p.decision_duration_s * inv)) + 2
        self._occ = np.pad(occ, pad, constant_values=True)
        # distance [m] from each cell centre to the nearest occupied cell centre: a decision
        # whose path stays within (that distance - one cell diagonal) of its start cell
        # cannot reach an occupied cell, so its per-tick lookup is skipped
        from scipy.ndimage import distance_transform_edt

        self._free_dist = distance_transform_edt(~self._occ) * layout.resolution
        self._diag = math.sqrt(2.0) * layout.resolution
        self._tick_t = p.control_dt * np.arange(1, p.ticks_per_decision + 1)
        # one (9, 18) matrix maps a stacked bin to the decision's rows: x, y, yaw, v, omega,
        # v_ref, omega_ref, cumulative length, time
        self._w = w = np.zeros((9, 18))
        for i in range(2, 8):
            w[i, i] = 1.0
        self._local: dict[tuple, np.ndarray] = {}

    def _reset(self, x, y, yaw) -> None:
        self._x, self._y, self._yaw = x, y, yaw

    def set_pose(self, pose) -> None:
        """Teleport (at rest) without the collision check of `reset` and without resetting
        the clock (used to compare single decisions against MuJoCo)."""
        x, y, yaw = (float(c) for c in pose)
        yaw = wrap_angle(yaw)
        self._reset(x, y, yaw)
        self._pose = (x, y, yaw)

    def place(self, pose) -> None:
        """Adopt a pose computed elsewhere verbatim (at rest; no collision check, no yaw
        wrap, clock unchanged): the kinematic env moves the robot with its vectorised task
        model and keeps this backend's ``pose`` in step with it."""
        x, y, yaw = pose = tuple(map(float, pose))
        self._x, self._y, self._yaw = x, y, yaw  # `_reset`, inlined
        self._pose = pose

    def warm_up(self, step_length_m: float = 1.0) -> int:
        """Compute every table bin for this step length; returns the number of bins."""
        step = float(step_length_m)
        for k in range(-TABLE_HALF_BINS, TABLE_HALF_BINS):
            self._bin(step, k)
        return 2 * TABLE_HALF_BINS + 1

    def _bin(self, step: float, k: int) -> tuple:
        """(stacked bin, min and max relative yaw, max distance from the start) of bin k."""
        key = (step, k)
        m = self._local.get(key)
        if m is None:
            a = table_pair(self.params, step, self.lag_v_s, self.lag_omega_s, k)
            b = a[:8] + a[8:16]
            yaw_lo = float(min(a[2].min(), b[2].min()))
            yaw_hi = float(max(a[2].max(), b[2].max()))
            reach = float(max(np.hypot(a[0], a[1]).max(), np.hypot(b[0], b[1]).max()))
            m = self._local[key] = (a, yaw_lo, yaw_hi, reach)
        return m

    def _run_decision(self, heading: float, step: float) -> DecisionResult:
        x0, y0, yaw0 = self._x, self._y, self._yaw
        p = self.params
        inv, pad = self._inv_res, self._pad
        ci, cj = int(x0 * inv) + pad, int(y0 * inv) + pad
        if self.exact:
            t = closed_loop(self.tracker, self.lag_v_s, self.lag_omega_s, heading, step,
                            x0, y0, yaw0)
            out = np.empty((9, t.shape[1]))
            out[:8] = t
            out[8] = self._tick_t + self.time
            check, wrap = True, True
        else:
            e0 = wrap_angle(heading - yaw0)
            u = e0 / BIN_RAD
            k = math.floor(u)
            if k >= TABLE_HALF_BINS:  # rounding at e0 -> +pi
                k = TABLE_HALF_BINS - 1
            f = u - k
            entry = self._local.get((step, k))
            if entry is None:
                entry = self._bin(step, k)
            m, yaw_lo, yaw_hi, reach = entry
            c, s = math.cos(yaw0), math.sin(yaw0)
            fc, fs = f * c, f * s
            w = self._w
            # x, y: rotate (A + f D) by yaw0 and translate; the rest: A + f D (+ offsets)
            w[0, 0], w[0, 1], w[0, 8], w[0, 9], w[0, 16] = c, -s, fc, -fs, x0
            w[1, 0], w[1, 1], w[1, 8], w[1, 9], w[1, 16] = s, c, fs, fc, y0
            w[2, 10], w[2, 16] = f, yaw0
            w[3, 11] = w[4, 12] = w[5, 13] = w[6, 14] = w[7, 15] = f
            w[8, 17], w[8, 16] = 1.0, self.time
            out = w @ m
            check = reach + self._diag >= self._free_dist[cj, ci]
            wrap = yaw0 + yaw_lo < -math.pi or yaw0 + yaw_hi >= math.pi
        collided = False
        if check:
            gi = (out[:2] * inv).astype(np.intp)
            hit = self._occ[gi[1] + pad, gi[0] + pad]
            first = int(hit.argmax())
            collided = bool(hit[first])
        if collided:
            if first == 0:  # blocked at once: one sample, at rest where it stands
                out = out[:, :1].copy()
                out[0, 0], out[1, 0], out[2, 0], out[7, 0] = x0, y0, yaw0, 0.0
            else:
                out = out[:, :first]
            out[3:5, -1] = 0.0
            duration = p.control_dt * out.shape[1]
        else:
            duration = p.decision_duration_s
        yaws = out[2]
        if wrap:
            yaws += math.pi
            yaws %= _TWO_PI
            yaws -= math.pi
        x, y, yaw = float(out[0, -1]), float(out[1, -1]), float(yaws[-1])
        self._x, self._y, self._yaw = x, y, yaw
        if self._tick_hook is not None:
            self._call_tick_hook(out, yaws)
        self.time += duration
        self.ticks += out.shape[1]
        return DecisionResult._make(
            (x, y, yaw), out[:2].T, yaws, out[8], out[3], out[4], duration,
            float(out[7, -1]), collided, None, out[5], out[6])

    def _call_tick_hook(self, out: np.ndarray, yaws: np.ndarray) -> None:
        """`Backend.set_tick_hook`: the decision's tabulated per-tick poses, after the fact
        (a kinematic decision is one table lookup, so there is no state in between)."""
        hook, every, tick0 = self._tick_hook, self._tick_every, self.ticks
        for i in range((-tick0 - 1) % every, out.shape[1], every):
            hook(tick0 + i + 1, float(out[8, i]),
                 (float(out[0, i]), float(out[1, i]), float(yaws[i])))


class DecisionTable:
    """The kinematic backend's tabulated closed loop for N robots at once.

    The same table (`table_pair`, shared module cache), the same bin interpolation and the
    same collision rule on the inflated occupancy grid as `KinematicBackend`, and the same
    rounding: positions, yaw and path length come from the products of the backend's
    interpolation matrix with the bin (rotation, fraction and offset applied in one matrix
    product), here one small product per robot in a batched ``np.matmul``, so every
    robot's numbers equal `KinematicBackend`'s bit for bit and do not depend on N
    (tested). Used by the vectorised task model (`camp_mujoco.envs.task_model`).

    Args:
        layout: the hall (occupancy grid, resolution).
        params: `RobotParams`.
        step_length: target distance of one decision [m].
        lag_v_s, lag_omega_s: first-order plant lags [s] (`KINEMATIC_LAG`).
        sample_ticks: tick indices whose positions are asked for most often (the radio
            samples of a full decision); a contiguous copy of the table is kept for them.

    Attributes:
        n_ticks: control ticks T of a full decision.
        tick_times: (T,) time since the decision's start at the end of each tick [s].
    """

    def __init__(self, layout, params, step_length: float, lag_v_s: float = 0.0,
                 lag_omega_s: float = 0.0, sample_ticks: np.ndarray | None = None) -> None:
        from scipy.ndimage import distance_transform_edt

        self.params, self.step_length = params, float(step_length)
        self.lag_v_s, self.lag_omega_s = float(lag_v_s), float(lag_omega_s)
        self.n_ticks = n = params.ticks_per_decision
        self.tick_times = params.control_dt * np.arange(1, n + 1)
        self.sample_ticks = (np.arange(n) if sample_ticks is None
                             else np.asarray(sample_ticks, dtype=np.intp))
        self._inv = inv = 1.0 / layout.resolution
        self._pad = pad = int(math.ceil(params.max_speed * params.decision_duration_s * inv)) + 2
        self._occ = np.pad(layout.occupancy(inflate=True), pad, constant_values=True)
        self._free_dist = distance_transform_edt(~self._occ) * layout.resolution
        self._diag = math.sqrt(2.0) * layout.resolution
        bins = 2 * TABLE_HALF_BINS
        # per bin: (5, T) rows A_x, A_y, D_x, D_y, 1 (D = A_{k+1} - A_k) for the positions,
        # the same at the sample ticks, and (T, 4) A_yaw, D_yaw, A_len, D_len per tick
        self._xy = np.zeros((bins, 5, n))
        self._xy_samples = np.zeros((bins, 5, len(self.sample_ticks)))
        # per bin and tick the (3, 2) right factor of yaw and length:
        # [[A_yaw, A_len], [D_yaw, D_len], [1, 0]]
        self._yaw_len = np.zeros((bins, n, 3, 2))
        self._reach = np.zeros(bins)  # + one cell diagonal
        self._yaw_lo = np.zeros(bins)
        self._yaw_hi = np.zeros(bins)
        self._filled = np.zeros(bins, dtype=bool)
        self._complete = False  # every bin filled: `lookup` skips the check
        # one robot (`lookup_one`): the same numbers as Python floats
        self._bin_scalars: dict[int, tuple[float, float, float]] = {}
        self._yaw_len_end: dict[int, np.ndarray] = {}  # (1, 3, 2) views at the last tick

    def warm_up(self) -> int:
        """Fill every table bin now (otherwise each is filled at its first use); returns
        the number of bins."""
        self._fill(np.arange(2 * TABLE_HALF_BINS))
        return 2 * TABLE_HALF_BINS

    def _fill(self, k: np.ndarray) -> None:
        """Compute the missing table bins among ``k`` (N,) (bin index + TABLE_HALF_BINS)."""
        filled = self._filled[k]
        if filled.all():
            return
        for i in np.unique(k[~filled]).tolist():
            pair = table_pair(self.params, self.step_length, self.lag_v_s, self.lag_omega_s,
                              i - TABLE_HALF_BINS)
            a, d = pair[:8], pair[8:16]
            b = a + d
            self._xy[i] = np.vstack([a[0], a[1], d[0], d[1], np.ones(self.n_ticks)])
            self._xy_samples[i] = self._xy[i][:, self.sample_ticks]
            self._yaw_len[i, :, 0] = np.column_stack([a[2], a[7]])
            self._yaw_len[i, :, 1] = np.column_stack([d[2], d[7]])
            self._yaw_len[i, :, 2, 0] = 1.0
            self._yaw_lo[i] = min(a[2].min(), b[2].min())
            self._yaw_hi[i] = max(a[2].max(), b[2].max())
            self._reach[i] = max(np.hypot(a[0], a[1]).max(),
                                 np.hypot(b[0], b[1]).max()) + self._diag
            self._filled[i] = True
            self._bin_scalars[i] = (float(self._reach[i]), float(self._yaw_lo[i]),
                                    float(self._yaw_hi[i]))
            self._yaw_len_end[i] = self._yaw_len[i:i + 1, self.n_ticks - 1]
        self._complete = bool(self._filled.all())

    def lookup(self, x0: np.ndarray, y0: np.ndarray, yaw0: np.ndarray,
               heading: np.ndarray) -> "Decisions":
        """The decisions of N robots at rest at (x0, y0, yaw0) (N,) [m, m, rad] toward
        ``heading`` (N,) [rad]: bins, fractions and the collision pre-check.

        One robot (the single env) takes the same arithmetic on Python floats (``%`` is
        ``np.remainder``'s floored modulo, ``math.cos`` / ``math.sin`` round as numpy's
        float64 loops here; tested against N robots), without numpy's per-call cost."""
        if len(x0) == 1:
            return self.lookup_one(x0.item(0), y0.item(0), yaw0.item(0), heading.item(0),
                                   x0, y0, yaw0)
        e0 = np.remainder(heading - yaw0 + math.pi, _TWO_PI) - math.pi
        u = e0 / BIN_RAD
        k = np.minimum(np.floor(u), TABLE_HALF_BINS - 1)
        f = u - k
        k = k.astype(np.intp) + TABLE_HALF_BINS
        if not self._complete and not self._filled[k].all():
            self._fill(k)
        inv, pad = self._inv, self._pad
        cells = (np.array([y0, x0]) * inv).astype(np.intp)  # (2, N) grid rows, columns
        cells += pad
        check = self._reach[k] >= self._free_dist[cells[0], cells[1]]
        wrap = (yaw0 + self._yaw_lo[k] < -math.pi) | (yaw0 + self._yaw_hi[k] >= math.pi)
        c, s = np.cos(yaw0), np.sin(yaw0)
        # the backend's interpolation matrix, x and y rows, over (A_x, A_y, D_x, D_y, 1)
        w = np.empty((len(k), 2, 5))
        w[:, 0, 0] = w[:, 1, 1] = c
        w[:, 1, 0] = s
        np.negative(s, out=w[:, 0, 1])
        np.multiply(f, c, out=w[:, 0, 2])
        w[:, 1, 3] = w[:, 0, 2]
        np.multiply(f, s, out=w[:, 1, 2])
        np.negative(w[:, 1, 2], out=w[:, 0, 3])
        w[:, 0, 4] = x0
        w[:, 1, 4] = y0
        return Decisions(self, x0, y0, yaw0, k, f, w, check, wrap)

    def lookup_one(self, x0: float, y0: float, yaw0: float, heading: float, *rows
                   ) -> "Decisions":
        """`lookup` of one robot from Python floats, element by element as there
        (``rows``: its (1,) x0, y0, yaw0 arrays, kept by the result)."""
        u = wrap_angle(heading - yaw0) / BIN_RAD
        k = min(math.floor(u), TABLE_HALF_BINS - 1)
        f = u - k
        k += TABLE_HALF_BINS
        if not self._filled[k]:
            self._fill(np.array([k]))
        inv, pad = self._inv, self._pad
        reach, lo, hi = self._bin_scalars[k]
        check = reach >= self._free_dist.item(int(y0 * inv) + pad, int(x0 * inv) + pad)
        wrap = yaw0 + lo < -math.pi or yaw0 + hi >= math.pi
        c, s = math.cos(yaw0), math.sin(yaw0)
        fc, fs = f * c, f * s
        w = np.array([c, -s, fc, -fs, x0, s, c, fs, fc, y0]).reshape(1, 2, 5)
        dec = Decisions(self, *rows, None, None, w, None, None)
        dec.one = (k, f, check, wrap)
        return dec


class Decisions:
    """N looked-up decisions of a `DecisionTable`; positions on demand."""

    __slots__ = ("table", "x0", "y0", "yaw0", "k", "f", "w", "check", "wrap", "one")

    def __init__(self, table: DecisionTable, x0, y0, yaw0, k, f, w, check, wrap):
        self.table = table
        self.x0, self.y0, self.yaw0 = x0, y0, yaw0
        self.k, self.f, self.w = k, f, w
        self.check, self.wrap = check, wrap
        # one robot (`DecisionTable.lookup_one`): (bin, fraction, check, wrap) as Python
        # scalars, and k, f, check, wrap None
        self.one = None

    def sample_xy(self) -> np.ndarray:
        """(N, 2, S) positions (x, y) [m] of every robot at the table's sample ticks (the
        same numbers as the columns of `xy`: each is its own product)."""
        if self.one is not None:
            k = self.one[0]
            return np.matmul(self.w, self.table._xy_samples[k:k + 1])
        return np.matmul(self.w, self.table._xy_samples[self.k])

    def xy(self, rows: np.ndarray, ticks: int | None = None) -> np.ndarray:
        """(n, 2, ticks) positions (x, y) [m] of ``rows`` at the first ``ticks`` ticks
        (default all). One robot: ``rows`` is ignored (its view of the bin, no gather)."""
        if self.one is not None:
            k = self.one[0]
            m, w = self.table._xy[k:k + 1], self.w
        else:
            m, w = self.table._xy[self.k[rows]], self.w[rows]
        if ticks is not None:
            m = m[:, :, :ticks]
        return np.matmul(w, m)

    def yaw_length_at(self, tick: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Heading [rad] (wrapped to [-pi, pi) where the bin leaves that range, as the
        backend does) and path length [m] of every robot at tick ``tick`` (N,)."""
        if self.one is not None:  # one robot: the same product, the wrap on floats
            k, f, _, wrap = self.one
            t = tick.item(0)
            w = np.array((1.0, f, self.yaw0.item(0), 1.0, f, 0.0)).reshape(1, 2, 3)
            table = self.table
            m = (table._yaw_len_end[k] if t == table.n_ticks - 1
                 else table._yaw_len[k:k + 1, t])
            out = np.matmul(w, m)
            if wrap:
                out[0, 0, 0] = wrap_angle(out.item(0))
            return out[:, 0, 0], out[:, 1, 1]
        n = len(self.k)
        m = self.table._yaw_len[self.k, tick]  # (N, 3, 2)
        # rows (1, f, yaw0) and (1, f, 0), as the backend's matrix does it
        w = np.empty((n, 2, 3))
        w[:, :, 0] = 1.0
        w[:, :, 1] = self.f[:, None]
        w[:, 0, 2] = self.yaw0
        w[:, 1, 2] = 0.0
        out = np.matmul(w, m)
        yaw, length = out[:, 0, 0], out[:, 1, 1]
        yaw = np.where(self.wrap, np.remainder(yaw + math.pi, _TWO_PI) - math.pi, yaw)
        return yaw, length

    def first_hits(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For ``rows`` (n,) the first tick whose position is on an occupied cell of the
        inflated grid, whether there is one, and the positions of every tick:
        ((n,) int, (n,) bool, (n, 2, T) [m])."""
        t = self.table
        xy = self.xy(rows)
        g = (xy * t._inv).astype(np.intp)
        hit = t._occ[g[:, 1] + t._pad, g[:, 0] + t._pad]
        first = hit.argmax(axis=1)
        return first, hit[np.arange(len(rows)), first], xy
