"""The warehouse floor plan: hall, walls, shelf racks, start region and goal.

Coordinates are metres, x east and y north, origin at the hall's bottom-left corner. A
`Layout` answers the geometric questions every other part asks: is a disc robot at these
positions in collision, which grid cells are occupied, is the straight line between a base
station and these points blocked by a rack (and by how many), and where may a robot start.

Grids are indexed ``[iy, ix]`` (row = y); cell ``(iy, ix)`` has its centre at
``((ix + 0.5) * resolution, (iy + 0.5) * resolution)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Box", "Rect", "Goal", "Layout", "FREE_CANDIDATES", "FREE_TRIES"]

#: `Layout.sample_free`: candidate positions drawn per try (at least) and the number of tries.
FREE_CANDIDATES, FREE_TRIES = 16, 10_000


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle on the floor. All values in metres."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def depth(self) -> float:
        return self.ymax - self.ymin

    @property
    def center(self) -> tuple[float, float]:
        return (0.5 * (self.xmin + self.xmax), 0.5 * (self.ymin + self.ymax))

    def overlaps(self, other: Rect, margin: float = 0.0) -> bool:
        """True if the two rectangles, this one grown by ``margin``, share interior area."""
        return (
            self.xmin - margin < other.xmax
            and other.xmin < self.xmax + margin
            and self.ymin - margin < other.ymax
            and other.ymin < self.ymax + margin
        )

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """Boolean mask of points inside (boundary included). ``xy``: (..., 2) [m]."""
        xy = np.asarray(xy, dtype=float)
        x, y = xy[..., 0], xy[..., 1]
        return (x >= self.xmin) & (x <= self.xmax) & (y >= self.ymin) & (y <= self.ymax)


@dataclass(frozen=True)
class Box(Rect):
    """A static obstacle: an axis-aligned box standing on the floor.

    ``height`` [m] matters for radio line of sight (a ray from a high antenna may pass over a
    low rack); for the robot every box is an obstacle whatever its height.
    """

    height: float = 2.0
    name: str = ""
    kind: str = "shelf"  # "shelf" or "wall"


@dataclass(frozen=True)
class Goal:
    """Goal position [m] and the distance [m] within which it counts as reached."""

    x: float
    y: float
    tolerance: float

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y])


@dataclass(frozen=True)
class Layout:
    """A rectangular hall with interior walls and shelf racks.

    Args:
        width: hall extent along x [m].
        depth: hall extent along y [m].
        resolution: side of one grid cell [m]; the radio map uses the same grid.
        obstacles: interior walls and shelf racks.
        start_region: where episodes may start (robot centre).
        goal: the navigation goal.
        robot_radius: radius of the disc that bounds the robot's footprint [m].
        wall_height: height of the outer walls [m] (rendering only).

    The outer walls are implicit: the robot disc must stay inside ``[0, width] x [0, depth]``.
    """

    width: float
    depth: float
    resolution: float
    obstacles: tuple[Box, ...]
    start_region: Rect
    goal: Goal
    robot_radius: float
    wall_height: float = 4.0
    _boxes: np.ndarray = field(init=False, repr=False, compare=False)
    _free_cells: list = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        boxes = np.array(
            [[b.xmin, b.ymin, b.xmax, b.ymax, b.height] for b in self.obstacles], dtype=float
        ).reshape(-1, 5)
        object.__setattr__(self, "_boxes", boxes)
        object.__setattr__(self, "_free_cells", [])  # filled by `certainly_free`

    # ------------------------------------------------------------------ grid
    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(ny, nx)``."""
        return (int(round(self.depth / self.resolution)), int(round(self.width / self.resolution)))

    @property
    def x_centers(self) -> np.ndarray:
        """Cell-centre x coordinates, shape (nx,) [m]."""
        return (np.arange(self.shape[1]) + 0.5) * self.resolution

    @property
    def y_centers(self) -> np.ndarray:
        """Cell-centre y coordinates, shape (ny,) [m]."""
        return (np.arange(self.shape[0]) + 0.5) * self.resolution

    def cell_centers(self) -> np.ndarray:
        """All cell centres, shape (ny, nx, 2) [m]."""
        xx, yy = np.meshgrid(self.x_centers, self.y_centers)
        return np.stack([xx, yy], axis=-1)

    def to_cell(self, xy: np.ndarray) -> np.ndarray:
        """Grid index ``(iy, ix)`` of each point, shape (..., 2), clipped to the grid."""
        xy = np.asarray(xy, dtype=float)
        ny, nx = self.shape
        ix = np.clip(np.floor(xy[..., 0] / self.resolution).astype(int), 0, nx - 1)
        iy = np.clip(np.floor(xy[..., 1] / self.resolution).astype(int), 0, ny - 1)
        return np.stack([iy, ix], axis=-1)

    def occupancy(self, inflate: bool = True) -> np.ndarray:
        """Occupied cells, shape (ny, nx) bool.

        With ``inflate`` a cell is occupied when a robot disc centred there would collide
        (the configuration space used for planning); without it, when its centre lies in an
        obstacle.
        """
        # Rasterised box by box over the window of cells each box can reach: the same
        # comparisons as `in_collision` / `_inside_any` on every cell centre, in O(cells +
        # covered cells) time and O(cells) memory instead of cells x boxes temporaries.
        xc, yc = self.x_centers, self.y_centers
        r = self.robot_radius if inflate else 0.0
        if inflate:
            to_x = np.minimum(xc, self.width - xc)
            to_y = np.minimum(yc, self.depth - yc)
            occ = np.minimum(to_y[:, None], to_x[None, :]) < r
        else:
            occ = np.zeros(self.shape, dtype=bool)
        res = self.resolution
        for x0, y0, x1, y1, _ in self._boxes:
            ix0, ix1 = self._window(x0 - r, x1 + r, res, len(xc))
            iy0, iy1 = self._window(y0 - r, y1 + r, res, len(yc))
            if ix0 >= ix1 or iy0 >= iy1:
                continue
            x, y = xc[ix0:ix1][None, :], yc[iy0:iy1][:, None]
            if inflate:
                dx = np.maximum(x0 - x, x - x1)
                dy = np.maximum(y0 - y, y - y1)
                outside = np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))
                hit = ((dx <= 0) & (dy <= 0)) | (outside < r)
            else:
                hit = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
            occ[iy0:iy1, ix0:ix1] |= hit
        return occ

    @staticmethod
    def _window(lo: float, hi: float, res: float, n: int) -> tuple[int, int]:
        """Index range [i0, i1) of the cell centres (i + 0.5) res within [lo, hi], one cell
        wider on each side (the exact comparison is done on the window)."""
        i0 = max(int(np.floor(lo / res - 0.5)) - 1, 0)
        i1 = min(int(np.ceil(hi / res - 0.5)) + 2, n)
        return i0, i1

    # ------------------------------------------------------------- collision
    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance [m] from each point to the nearest obstacle surface or outer wall.

        ``xy``: (N, 2). Points inside an obstacle get a negative value (minus the depth of
        penetration along the shallower axis), so ``clearance < radius`` means collision.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        x, y = xy[:, 0], xy[:, 1]
        to_walls = np.minimum.reduce([x, self.width - x, y, self.depth - y])
        if len(self._boxes) == 0:
            return to_walls
        b = self._boxes
        dx = np.maximum(b[None, :, 0] - x[:, None], x[:, None] - b[None, :, 2])  # (N, M)
        dy = np.maximum(b[None, :, 1] - y[:, None], y[:, None] - b[None, :, 3])
        outside = np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))
        inside = np.minimum(np.maximum(dx, dy), 0.0)
        signed = np.where((dx <= 0) & (dy <= 0), inside, outside)
        return np.minimum(to_walls, signed.min(axis=1))

    def in_collision(self, xy: np.ndarray, radius: float | None = None) -> np.ndarray:
        """True where a disc of ``radius`` (default: the robot's) centred at ``xy`` touches
        an obstacle or leaves the hall. ``xy``: (N, 2) or (2,); returns (N,) bool."""
        r = self.robot_radius if radius is None else radius
        return self.clearance(xy) < r

    def certainly_free(self, xy: np.ndarray) -> np.ndarray:
        """(N,) bool for points ``xy`` (N, 2) [m]: True only where `in_collision` (default
        radius) is certainly False, from a grid lookup instead of the exact test (False
        means "not known"; see `_free_cell_grid`)."""
        free = self._free_cell_grid()
        ny, nx = free.shape
        cells = np.floor(np.asarray(xy, dtype=float) / self.resolution).astype(np.intp)
        np.clip(cells, 0, (nx - 1, ny - 1), out=cells)
        return free[cells[:, 1], cells[:, 0]]

    def _free_cell_grid(self) -> np.ndarray:
        """(ny, nx) bool, built on first use: cells where a robot centred anywhere in the
        cell cannot collide. The clearance at the cell centre, less half the cell diagonal
        (clearance is 1-Lipschitz) and a rounding margin of 1 um, exceeds the robot radius.
        The hall's border cells never qualify, so a point outside the hall whose cell index
        is clipped onto them is never claimed free."""
        if not self._free_cells:
            ny, nx = self.shape
            centres = self.cell_centers().reshape(-1, 2)
            chunk = max(64, 2**20 // max(len(self._boxes), 1))  # bounds the (n, M) temporaries
            clear = np.concatenate([self.clearance(centres[i:i + chunk])
                                    for i in range(0, len(centres), chunk)])
            slack = 0.5 * math.sqrt(2.0) * self.resolution + 1e-6
            self._free_cells.append((clear - slack > self.robot_radius).reshape(ny, nx))
        return self._free_cells[0]

    def _inside_any(self, xy: np.ndarray, margin: float) -> np.ndarray:
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        if len(self._boxes) == 0:
            return np.zeros(len(xy), dtype=bool)
        b = self._boxes
        x, y = xy[:, None, 0], xy[:, None, 1]
        return (
            (x >= b[:, 0] - margin) & (x <= b[:, 2] + margin)
            & (y >= b[:, 1] - margin) & (y <= b[:, 3] + margin)
        ).any(axis=1)

    def segment_in_collision(self, start: np.ndarray, end: np.ndarray, step: float | None = None
                             ) -> bool:
        """True if the disc robot collides anywhere on the straight segment start -> end.

        The segment is sampled every ``step`` metres (default: a quarter of the robot
        radius, fine enough that no obstacle thinner than half the radius is skipped).
        """
        start, end = np.asarray(start, float), np.asarray(end, float)
        step = 0.25 * self.robot_radius if step is None else step
        n = max(2, int(np.ceil(np.linalg.norm(end - start) / step)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return bool(self.in_collision(start + t * (end - start)).any())

    def sample_free(self, rng: np.random.Generator, n: int = 1,
                    region: Rect | None = None, max_tries: int = FREE_TRIES) -> np.ndarray:
        """Draw ``n`` collision-free robot positions uniformly in ``region`` (default: the
        start region). Returns (n, 2) [m]; raises ValueError if the region has no room."""
        region = self.start_region if region is None else region
        out = np.empty((0, 2))
        for _ in range(max_tries):
            need = n - len(out)
            cand = rng.uniform([region.xmin, region.ymin], [region.xmax, region.ymax],
                               size=(max(need * 2, FREE_CANDIDATES), 2))
            cand = cand[~self.in_collision(cand)]
            out = np.concatenate([out, cand[:need]])
            if len(out) >= n:
                return out
        raise ValueError(f"no collision-free position found in {region} after {max_tries} tries")

    def sample_free_each(self, rngs) -> np.ndarray:
        """One collision-free start-region position per generator in ``rngs`` (R of them),
        each exactly ``sample_free(rng, 1)`` (bit for bit, and the generators end in the
        same state): a robot whose first candidate lies in a cell of `_free_cell_grid` takes
        it, the others' first tries go through one `in_collision` call. Returns (R, 2) [m];
        raises ValueError as ``sample_free``.

        A try of ``sample_free`` for one position is ``rng.uniform(low, high, (16, 2))``
        keeping the first free candidate; here it is ``low + (high - low) *
        rng.random((16, 2))``, numpy's own formula for ``uniform`` on the same doubles."""
        region = self.start_region
        low = np.array([region.xmin, region.ymin], dtype=float)
        span = np.array([region.xmax, region.ymax], dtype=float) - low
        lx, ly = low.tolist()
        sx, sy = span.tolist()
        grid, res = self._free_cell_grid(), self.resolution
        ny, nx = grid.shape
        xy = np.empty((len(rngs), 2))
        unsure, tries = [], []
        # robot by robot on Python floats (the same IEEE operations as the arrays: for the
        # few robots of a reset, cheaper than numpy calls); the exact test only where the
        # first candidate may collide
        for j, rng in enumerate(rngs):
            u = rng.random((FREE_CANDIDATES, 2))
            x, y = u.item(0) * sx + lx, u.item(1) * sy + ly
            ix = min(max(math.floor(x / res), 0), nx - 1)
            iy = min(max(math.floor(y / res), 0), ny - 1)
            xy[j] = x, y
            if not grid.item(iy, ix):
                unsure.append(j)
                tries.append(u)
        if not unsure:
            return xy
        unsure = np.array(unsure)
        cand = np.stack(tries)  # (k, 16, 2)
        cand *= span
        cand += low
        free = ~self.in_collision(cand.reshape(-1, 2)).reshape(len(unsure), -1)
        xy[unsure] = cand[np.arange(len(unsure)), free.argmax(axis=1)]
        for j in unsure[~free.any(axis=1)].tolist():
            rng = rngs[j]
            for _ in range(FREE_TRIES - 1):
                c = rng.random((FREE_CANDIDATES, 2)) * span + low
                ok = ~self.in_collision(c)
                if ok.any():
                    xy[j] = c[ok.argmax()]
                    break
            else:
                raise ValueError(f"no collision-free position found in {region} after "
                                 f"{FREE_TRIES} tries")
        return xy

    # ------------------------------------------------------------ line of sight
    def count_crossings(self, source: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """How many obstacles each straight 3-D ray from ``source`` to a target passes through.

        Args:
            source: (3,) transmitter position [m] (x, y, height).
            targets: (N, 3) receiver positions [m].

        Returns:
            (N,) int: the number of boxes (each ``[xmin, xmax] x [ymin, ymax] x [0, height]``)
            whose interior the segment intersects (slab method, vectorised over N x M).
        """
        src = np.asarray(source, dtype=float).reshape(3)
        dst = np.atleast_2d(np.asarray(targets, dtype=float))
        if len(self._boxes) == 0:
            return np.zeros(len(dst), dtype=int)
        b = self._boxes
        lo = np.stack([b[:, 0], b[:, 1], np.zeros(len(b))], axis=-1)  # (M, 3)
        hi = np.stack([b[:, 2], b[:, 3], b[:, 4]], axis=-1)
        d = dst - src  # (N, 3)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t1 = (lo[None] - src) * inv[:, None, :]  # (N, M, 3)
            t2 = (hi[None] - src) * inv[:, None, :]
        tmin = np.minimum(t1, t2)
        tmax = np.maximum(t1, t2)
        # A ray parallel to a slab hits it only if the source lies strictly inside it.
        parallel = d[:, None, :] == 0.0
        inside_slab = (src > lo) & (src < hi)  # (M, 3)
        tmin = np.where(parallel, np.where(inside_slab[None], -np.inf, np.inf), tmin)
        tmax = np.where(parallel, np.where(inside_slab[None], np.inf, -np.inf), tmax)
        t_enter = np.maximum(tmin.max(axis=-1), 0.0)
        t_exit = np.minimum(tmax.min(axis=-1), 1.0)
        return (t_exit > t_enter + 1e-9).sum(axis=1)

    def line_of_sight(self, source: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(N,) bool: True where no obstacle blocks the 3-D ray source -> target."""
        return self.count_crossings(source, targets) == 0
