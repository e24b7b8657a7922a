"""Action masks from local sensing: which headings the lidar says are safe to take.

`ActionMasker.mask(pose, ranges)` returns an int8 (8,) vector, 1 where the decision a
heading starts would not hit an obstacle the lidar has seen, 0 where it would. It uses
only what the robot knows locally: its pose (x, y, yaw) [m, m, rad], one lidar scan
``ranges`` (B,) [m] at the beam angles of its `LidarParams`, and its own decision model
(the tabulated closed loop of the heading tracker, `camp_mujoco.sim.kinematic.table_pair`,
the same table the kinematic backend steps with). It knows nothing of the map.

**Seen obstacles.** Each beam that returns less than ``range_max`` gives a hit point;
consecutive beams whose hit points are at most ``link_m`` apart (default the robot's
diameter: a gap the robot cannot pass anyway) are joined by a segment, so a wall seen by
several beams is a polyline rather than a row of dots. Beams that see nothing add nothing.

**Prediction.** For each heading the predicted path of the decision (150 control ticks, in
the world frame from the pose) is checked against the seen geometry:

- *body*: every tick's distance to the seen geometry must stay at or above
  ``min(clearance, d0 - 2 cm)``, where ``d0`` is the distance at the start (a
  robot already within the margin may move, but not closer);
- *grid* (``grid_resolution`` given, the kinematic backend's collision model): every grid
  cell the path visits must have its centre at least ``min(clearance, c0 - 2 cm)``
  from the seen geometry, ``c0`` the start cell's value (the kinematic backend ends a
  decision when the robot centre enters a cell whose centre is closer than the robot
  radius to an obstacle).

The clearance asked for is ``robot_radius + margin + beam_gap_allowance``: ``margin``
(default 0.05 m) absorbs the MuJoCo plant's few centimetres of deviation from the table
(with range noise of standard deviation sigma add ``3 sigma``; `LocalSensing` does), and
`ActionMasker.beam_gap_allowance` the geometry the beams miss between them (a box corner
between two beams; 0.18 m at 32 beams).

A mask is information only: the dynamics are unchanged, a masked heading can still be
stepped and still collides. When every heading is blocked (e.g. right against a rack
corner) the mask is all zeros by default; with ``least_bad=True`` it allows instead the
heading(s) of largest clearance, the one whose predicted path comes least far inside its
threshold (measured: `benchmarks/empty_mask.py`, where that heading collided far less often
than the others; `benchmarks/results/empty_mask.md`).

**What is measured, and what is assumed.** With exact ranges, a uniformly random policy
over the allowed headings made no collision on the kinematic backend in 10^4 decisions on
each shipped scenario (a test; `benchmarks/results/action_mask.md`), and none in MuJoCo
over the shorter runs there. That is evidence, not a proof: the margin is a bound for box
corners between beams, and the mask cannot see an obstacle that fits between two beams
within reach, so it assumes obstacle sides >= ``reach * fov / beams`` (reach ~1.8 m:
0.35 m at 32 beams; the thinnest shipped rack is 1.2 m).
"""

from __future__ import annotations

import math

import numpy as np

from camp_mujoco.robot.params import RobotParams
from camp_mujoco.robot.tracker import wrap_angle
from camp_mujoco.world.lidar import LidarParams, beam_angles

__all__ = ["ActionMasker", "seen_segments", "distance_to_segments"]

_TWO_PI = 2.0 * math.pi
_STRIDE = 5  #: the body check looks at every 5th control tick of the predicted path
#: a robot already within the margin may come this much [m] closer (turning in place)
_CREEP_M = 0.02


def _link_pairs(beams: int, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays (first, next) of the consecutive beam pairs of a scan of ``beams`` beams
    (``closed``: the last beam neighbours the first)."""
    if closed:
        first = np.arange(beams if beams >= 2 else 0)
        return first, (first + 1) % max(beams, 1)
    first = np.arange(max(beams - 1, 0))
    return first, first + 1


def seen_segments(origin: np.ndarray, yaw: float, ranges: np.ndarray, angles: np.ndarray,
                  range_max: float, link_m: float, closed: bool,
                  pairs: tuple[np.ndarray, np.ndarray] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The seen geometry of one scan as segments (S, 2) start and (S, 2) end points [m],
    world frame: a degenerate segment per hit point and one per pair of consecutive hits at
    most ``link_m`` apart (``closed``: the last beam neighbours the first, a 360 deg scan).
    ``pairs`` is `_link_pairs` of the scan, precomputed by a caller that scans often."""
    ranges = np.asarray(ranges, dtype=float)
    theta = yaw + angles
    pts = np.empty((len(ranges), 2))
    pts[:, 0] = ranges * np.cos(theta)
    pts[:, 1] = ranges * np.sin(theta)
    pts += np.asarray(origin, float)[:2]
    hit = ranges < range_max
    first, nxt = _link_pairs(len(ranges), closed) if pairs is None else pairs
    link = hit[first] & hit[nxt]
    gap = pts[nxt] - pts[first]
    link &= np.hypot(gap[:, 0], gap[:, 1]) <= link_m
    seen = pts[hit]
    a = np.concatenate([seen, pts[first[link]]])
    b = np.concatenate([seen, pts[nxt[link]]])
    return a, b


def distance_to_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray,
                         per_segment: bool = False) -> np.ndarray:
    """Distance [m] from each of ``points`` (N, 2) to the nearest segment ``a[j] -> b[j]``
    (S, 2 each): (N,) float, ``inf`` when there is no segment; with ``per_segment`` the
    (N, S) distances to every segment.

    Without ``per_segment``, degenerate segments (``a[j] == b[j]``: a lidar hit) are
    measured as points, which is the same arithmetic the segment formula does for them
    (projection 0), so the distances are bit-identical, for a third of the work."""
    points = np.asarray(points, float)
    if len(a) == 0:
        return np.full((len(points), 0) if per_segment else len(points), np.inf)
    ux, uy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]  # (S,)
    den = ux * ux + uy * uy
    if per_segment:
        inv = np.divide(1.0, den, out=np.zeros_like(den), where=den > 0)
        px = points[:, 0:1] - a[:, 0]  # (N, S)
        py = points[:, 1:2] - a[:, 1]
        t = (px * ux + py * uy) * inv
        np.clip(t, 0.0, 1.0, out=t)
        px -= t * ux
        py -= t * uy
        return np.sqrt(px * px + py * py)
    best = None  # (N,) squared distance to the nearest point segment
    point = den == 0.0
    if point.any():
        px = points[:, 0:1] - a[point, 0]  # (N, P)
        py = points[:, 1:2] - a[point, 1]
        px *= px
        py *= py
        px += py
        best = px.min(axis=1)
        line = ~point
        if not line.any():
            return np.sqrt(best)
        a, ux, uy, den = a[line], ux[line], uy[line], den[line]
    px = points[:, 0:1] - a[:, 0]  # (N, S) with S the proper segments
    py = points[:, 1:2] - a[:, 1]
    t = px * ux
    tmp = py * uy
    t += tmp
    t *= 1.0 / den
    np.maximum(t, 0.0, out=t)
    np.minimum(t, 1.0, out=t)
    np.multiply(t, ux, out=tmp)
    px -= tmp
    np.multiply(t, uy, out=tmp)
    py -= tmp
    px *= px
    py *= py
    px += py
    sq = px.min(axis=1)
    if best is not None:
        np.minimum(sq, best, out=sq)
    return np.sqrt(sq)


class ActionMasker:
    """Allowed headings from one lidar scan and the robot's decision model.

    Args:
        robot_params: the robot's limits and tracker timing (the decision table's key).
        step_length: the decision's target distance [m].
        lidar: the lidar whose ranges are passed to `mask`.
        headings: (A,) heading of each action [rad] (world frame, from east).
        robot_radius: radius of the disc that bounds the footprint [m], > 0.
        margin: extra clearance [m], >= 0, on top of `beam_gap_allowance` (see the
            module docstring).
        grid_resolution: cell side [m] of the kinematic backend's collision grid, or None
            to skip the grid check.
        lags: (lag_v_s, lag_omega_s) of the decision table [s] (the kinematic backend's).
        link_m: join consecutive hits at most this far apart [m] (default 2 x radius).

    The thresholds derived from these are computed once here: to change a parameter, build
    a new masker. The decision paths of the table bins are cached on first use (at most
    720 bins x 2 x 2 x T floats, ~3.5 MB; not pickled).
    """

    def __init__(self, robot_params: RobotParams, step_length: float, lidar: LidarParams,
                 headings, robot_radius: float, margin: float = 0.05,
                 grid_resolution: float | None = None, lags: tuple[float, float] | None = None,
                 link_m: float | None = None) -> None:
        from camp_mujoco.sim import KINEMATIC_LAG

        for name, value, positive in (("step_length", step_length, True),
                                      ("robot_radius", robot_radius, True),
                                      ("margin", margin, False)):
            v = float(value)
            if not math.isfinite(v) or (v <= 0 if positive else v < 0):
                raise ValueError(f"{name} must be a finite number {'>' if positive else '>='} "
                                 f"0 [m], got {value!r}")
        if grid_resolution is not None and not (math.isfinite(grid_resolution)
                                                and grid_resolution > 0):
            raise ValueError(f"grid_resolution must be a finite number > 0 [m] or None, got "
                             f"{grid_resolution!r}")
        self.robot_params = robot_params
        self.step_length = float(step_length)
        self.lidar = LidarParams.from_value(lidar)
        self.headings = np.asarray(headings, dtype=float).ravel()
        self.robot_radius = float(robot_radius)
        self.margin = float(margin)
        self.grid_resolution = None if grid_resolution is None else float(grid_resolution)
        lags = (KINEMATIC_LAG["lag_v_s"], KINEMATIC_LAG["lag_omega_s"]) if lags is None else lags
        self.lags = (float(lags[0]), float(lags[1]))
        self.link_m = 2.0 * self.robot_radius if link_m is None else float(link_m)
        self.angles = beam_angles(self.lidar)
        self._full_circle = self.lidar.fov >= _TWO_PI - 1e-12
        self._pairs = _link_pairs(len(self.angles), self._full_circle)
        # the clearance asked for and the reach of a decision [m] (see `clearances`)
        self._need = self.robot_radius + self.margin + self.beam_gap_allowance
        cell_diag = 0.0 if self.grid_resolution is None else self.grid_resolution * math.sqrt(2)
        self._reach = self.step_length * 1.5 + self._need + cell_diag
        # every `_STRIDE`-th tick is checked: a skipped tick is within `slack` of a checked one
        self._slack = 0.5 * _STRIDE * robot_params.max_speed * robot_params.control_dt
        self._table: np.ndarray | None = None  # (2 * TABLE_HALF_BINS, 2, 2, T), filled lazily
        self._filled = np.zeros(0, dtype=bool)

    def __getstate__(self) -> dict:
        """Pickled without the path table (a few MB once warm; refilled on use)."""
        state = dict(self.__dict__)
        state["_table"], state["_filled"] = None, np.zeros(0, dtype=bool)
        return state

    # ------------------------------------------------------------ prediction
    def _bin_paths(self, k: np.ndarray) -> np.ndarray:
        """(A, 2, 2, T) body-frame x, y of the bins ``k`` (A,) and their increments to bin
        k + 1, from the kinematic decision table (cached per bin)."""
        from camp_mujoco.sim.kinematic import TABLE_HALF_BINS, table_pair

        index = k + TABLE_HALF_BINS
        if len(self._filled) == 0:
            self._filled = np.zeros(2 * TABLE_HALF_BINS, dtype=bool)
        if self._filled[index].all():
            return self._table[index]
        for i in np.unique(index[~self._filled[index]]):
            pair = table_pair(self.robot_params, self.step_length, self.lags[0], self.lags[1],
                              int(i) - TABLE_HALF_BINS)
            if self._table is None:
                self._table = np.zeros((2 * TABLE_HALF_BINS, 2, 2, pair.shape[1]))
            self._table[i, 0] = pair[0:2]
            self._table[i, 1] = pair[8:10]
            self._filled[i] = True
        return self._table[index]

    def predicted_paths(self, pose) -> np.ndarray:
        """(A, T, 2) predicted robot positions [m] at every control tick of the decision
        each heading starts from ``pose`` (x, y, yaw), from the kinematic decision table."""
        from camp_mujoco.sim.kinematic import BIN_RAD, TABLE_HALF_BINS

        x0, y0, yaw0 = (float(v) for v in pose)
        e0 = wrap_angle(self.headings - yaw0)
        u = e0 / BIN_RAD
        k = np.minimum(np.floor(u), TABLE_HALF_BINS - 1).astype(int)
        f = (u - k)[:, None, None]
        p = self._bin_paths(k)  # (A, 2, 2, T)
        body = p[:, 0] + f * p[:, 1]  # (A, 2, T) body-frame x, y
        c, s = math.cos(yaw0), math.sin(yaw0)
        out = np.empty((len(k), body.shape[2], 2))
        out[..., 0] = x0 + c * body[:, 0] - s * body[:, 1]
        out[..., 1] = y0 + s * body[:, 0] + c * body[:, 1]
        return out

    # ----------------------------------------------------------------- masks
    @property
    def beam_gap_allowance(self) -> float:
        """Clearance [m] added for geometry the beams miss: a box corner between two beams
        ``delta = fov / beams`` apart within the decision's reach sticks out at most
        ``reach * tan(delta / 2)`` past what the beams show, reach = step length + robot
        radius + half a grid cell diagonal + margin (1.79 m: 0.18 m at 32 beams, 0.09 m
        at 64; measured worst case on the shipped scenarios' paths: 0.20 m and 0.09 m)."""
        spacing = self.lidar.fov / self.lidar.beams if self.lidar.beams > 1 else self.lidar.fov
        half_cell = 0.0 if self.grid_resolution is None else self.grid_resolution / math.sqrt(2)
        reach = self.step_length + self.robot_radius + half_cell + self.margin
        return reach * math.tan(min(0.5 * spacing, 1.5))

    def clearances(self, pose, ranges) -> np.ndarray:
        """(A,) margin [m] by which each heading's predicted path clears its threshold
        (see the module docstring: every fifth tick for the body check, every visited grid
        cell centre for the grid check); a heading is allowed where it is >= 0."""
        ranges = np.asarray(ranges, dtype=float).ravel()
        if ranges.shape != self.angles.shape:
            raise ValueError(f"ranges must have shape {self.angles.shape} (one per beam), got "
                             f"{ranges.shape}")
        x0, y0, yaw0 = (float(v) for v in pose)
        a, b = seen_segments((x0, y0), yaw0, ranges, self.angles, self.lidar.range_max,
                             self.link_m, self._full_circle, self._pairs)
        n_a = len(self.headings)
        if len(a) == 0:
            return np.full(n_a, math.inf)
        need, reach, res = self._need, self._reach, self.grid_resolution
        d_seg = distance_to_segments(np.array([[x0, y0]]), a, b, per_segment=True)[0]  # (S,)
        d0 = float(d_seg.min())
        near = d_seg <= reach
        if not near.any():  # nothing seen within reach of any decision
            return np.full(n_a, d0 - reach)
        a, b = a[near], b[near]
        paths = self.predicted_paths(pose)  # (A, T, 2)
        pts = paths[:, _STRIDE - 1::_STRIDE]
        n_pts = pts.shape[0] * pts.shape[1]
        query = [pts.reshape(-1, 2)]
        if res is not None:
            # the cells the ticks visit, one row per entry into a cell (~10 per heading; a
            # cell entered twice counts twice, which leaves each heading's minimum as is)
            cells = np.floor(paths * (1.0 / res)).astype(np.int64)  # (A, T, 2)
            entered = np.empty(cells.shape[:2], dtype=bool)
            entered[:, 0] = True
            np.any(cells[:, 1:] != cells[:, :-1], axis=2, out=entered[:, 1:])
            starts = np.zeros(n_a, dtype=np.int64)
            np.cumsum(entered.sum(axis=1)[:-1], out=starts[1:])
            query += [(cells[entered] + 0.5) * res,
                      (np.floor(np.array([[x0, y0]]) / res) + 0.5) * res]
        # one distance evaluation for the body ticks, the visited cell centres and the
        # start cell's centre
        d = distance_to_segments(np.concatenate(query) if len(query) > 1 else query[0], a, b)
        value = d[:n_pts].reshape(n_a, -1).min(axis=1) - min(need + self._slack, d0 - _CREEP_M)
        if res is not None:
            per_heading = np.minimum.reduceat(d[n_pts:-1], starts)
            c0 = float(d[-1])
            value = np.minimum(value, per_heading - min(need, c0 - _CREEP_M))
        return value

    def mask(self, pose, ranges, least_bad: bool = False) -> np.ndarray:
        """int8 (A,): 1 where the heading's decision stays clear of everything the scan
        ``ranges`` (B,) [m] taken at ``pose`` (x, y, yaw) shows, else 0. When no heading
        is clear and ``least_bad`` is set, 1 for the heading(s) of largest clearance
        instead, so the mask is never empty."""
        clearance = self.clearances(pose, ranges)
        allowed = clearance >= 0
        if least_bad and not allowed.any():
            allowed = clearance == clearance.max()
        return allowed.astype(np.int8)
