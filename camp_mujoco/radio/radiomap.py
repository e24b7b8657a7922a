"""The radio map of a warehouse: per-cell RSRP on the layout grid and the maps derived from it.

:meth:`RadioMap.build` computes, for every gNB cell ``c`` and grid cell centre ``p`` (at the
UE antenna height ``RadioConfig.ue_height``):

1. ``d3d`` = 3-D distance antenna -> ``p`` [m], clamped below at the model's minimum
   distance (1 m) so that map cells right under an antenna get the 1 m value instead of an
   error (the public ``path_loss_db`` raises instead; distances above the model's maximum
   still raise ``PathLossRangeError``);
2. ``k`` = number of obstacles the straight 3-D ray crosses (``Layout.count_crossings``),
   LOS iff ``k == 0``;
3. ``PL`` = TR 38.901 LOS or NLOS path loss + ``penetration_loss_db * k``;
4. ``SF = sigma_state * F_state`` with ``F_LOS``, ``F_NLOS`` two independent unit correlated
   fields per cell (decorrelation distance of that state, see ``shadowing``), if
   ``RadioConfig.shadowing``;
5. ``RSRP = P_tx / RE + G_tx + G_rx - PL - SF`` [dBm per resource element], stored float32.

The serving cell, handover region and probability, SINR and throughput follow from the RSRP
by :func:`camp_mujoco.radio.derived.derive_maps` (definitions there).

Lookups at continuous positions (:meth:`RadioMap.rsrp_at`, :meth:`RadioMap.sample`,
:meth:`RadioMap.rsrp_along`) are bilinear between cell centres and clamped at the grid edge
(points beyond the outermost centres, or outside the hall, take the edge values). A single
point takes a scalar fast path; N points gather all four corners of their patches in one
``take`` from a per-map patch table. Measured on the (shared, 2-core) development machine
at load ~2.5: ``rsrp_at`` about 4 us per call for N = 1, 13 us for N = 75 and 42 us for
N = 1000 (two cells); ``sample`` about 4 us and 34 us; ``rsrp_along`` 9 us for the 75
radio samples of a decision (the env's inner loop).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from camp_mujoco._version import __version__
from camp_mujoco.radio.config import BaseStation, RadioConfig
from camp_mujoco.radio.derived import derive_maps
from camp_mujoco.radio.errors import RadioMapError
from camp_mujoco.radio.pathloss import (
    decorrelation_distance_m,
    distance_range_m,
    path_loss_db,
    shadow_fading_sigma_db,
)
from camp_mujoco.radio.shadowing import cell_field_key, correlated_field, field_generator
from camp_mujoco.world.layout import Layout

__all__ = ["RadioMap", "SAMPLED_MAPS", "validate_fields"]

#: Float maps accepted by :meth:`RadioMap.sample`.
SAMPLED_MAPS = ("serving_rsrp_dbm", "sinr_db", "throughput_mbps", "handover_probability")

#: field -> (dtype kind, dtype or None, shape spec); shape letters C, Y, X.
_FIELD_SPEC: dict[str, tuple[np.dtype, str]] = {
    "x": (np.dtype(np.float64), "X"),
    "y": (np.dtype(np.float64), "Y"),
    "rsrp_dbm": (np.dtype(np.float32), "CYX"),
    "los": (np.dtype(bool), "CYX"),
    "serving_cell": (np.dtype(np.int32), "YX"),
    "handover_region": (np.dtype(bool), "YX"),
    "handover_probability": (np.dtype(np.float32), "YX"),
    "sinr_db": (np.dtype(np.float32), "YX"),
    "throughput_mbps": (np.dtype(np.float32), "YX"),
}
_ARRAY_FIELDS = tuple(_FIELD_SPEC)
#: Targets x obstacles per count_crossings call: bounds its N x M x 3 float64 temporaries
#: (24 MiB each) whatever the number of obstacles M.
_CROSSING_BUDGET = 2**20


def validate_fields(fields: Mapping[str, object], source: str = "RadioMap") -> None:
    """Check names, dtypes, shapes and finiteness of radio-map fields.

    Raises:
        RadioMapError: naming ``source``, the field and the offending dtype/shape/value.
    """
    for name in (*_ARRAY_FIELDS, "cell_names"):
        if name not in fields:
            raise RadioMapError(f"{source}: missing field {name!r}")
    names = tuple(fields["cell_names"])
    if not names or not all(isinstance(n, str) for n in names):
        raise RadioMapError(f"{source}: field 'cell_names' must be a non-empty sequence of str, "
                            f"got {names!r}")
    if len(set(names)) != len(names):
        raise RadioMapError(f"{source}: field 'cell_names' has duplicates: {names!r}")
    x, y = fields["x"], fields["y"]
    for name in ("x", "y"):
        a = fields[name]
        if not isinstance(a, np.ndarray) or a.ndim != 1 or a.shape[0] < 2:
            raise RadioMapError(f"{source}: field {name!r} must be a 1-D array of >= 2 cell "
                                f"centres, got shape {getattr(a, 'shape', None)}")
    dims = {"C": len(names), "Y": y.shape[0], "X": x.shape[0]}
    for name, (dtype, spec) in _FIELD_SPEC.items():
        a = fields[name]
        if not isinstance(a, np.ndarray):
            raise RadioMapError(f"{source}: field {name!r} is not an array ({type(a).__name__})")
        if a.dtype != dtype:
            raise RadioMapError(f"{source}: field {name!r} has dtype {a.dtype}, expected {dtype}")
        shape = tuple(dims[s] for s in spec)
        if a.shape != shape:
            raise RadioMapError(f"{source}: field {name!r} has shape {a.shape}, expected {shape} "
                                f"(C={dims['C']}, ny={dims['Y']}, nx={dims['X']})")
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            bad = a[~np.isfinite(a)].flat[0]
            idx = tuple(int(i[0]) for i in np.nonzero(~np.isfinite(a)))
            raise RadioMapError(f"{source}: field {name!r} has non-finite value {bad} at index "
                                f"{idx}")
    for name, a in (("x", x), ("y", y)):
        step = np.diff(a)
        if not (step > 0).all() or not np.allclose(step, step[0], rtol=1e-9, atol=1e-12):
            raise RadioMapError(f"{source}: field {name!r} must be uniformly increasing")
    if not np.isclose(x[1] - x[0], y[1] - y[0], rtol=1e-9):
        raise RadioMapError(f"{source}: fields 'x' and 'y' have different spacings "
                            f"{x[1] - x[0]} and {y[1] - y[0]}")
    sc = fields["serving_cell"]
    bad_sc = (sc < 0) | (sc >= dims["C"])
    if bad_sc.any():
        raise RadioMapError(f"{source}: field 'serving_cell' has value {int(sc[bad_sc][0])} "
                            f"outside 0..{dims['C'] - 1}")
    if not isinstance(fields.get("metadata", {}), Mapping):
        raise RadioMapError(f"{source}: field 'metadata' must be a mapping")


def _clean_metadata(metadata: Mapping[str, object]) -> dict[str, str | float | int]:
    """Copy of ``metadata`` with numpy scalars unwrapped and bools as 0/1 ints; anything but
    str keys and str/int/float values raises RadioMapError (the npz stores it as JSON)."""
    if not isinstance(metadata, Mapping):
        raise RadioMapError(f"RadioMap: field 'metadata' must be a mapping, got "
                            f"{type(metadata).__name__}")
    out: dict[str, str | float | int] = {}
    for k, v in metadata.items():
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, bool):
            v = int(v)
        if not isinstance(k, str) or not isinstance(v, (str, int, float)):
            raise RadioMapError(f"RadioMap: field 'metadata' entry {k!r}: {v!r} is not "
                                f"str -> str | int | float")
        out[k] = v
    return out


@dataclass(frozen=True, eq=False)
class RadioMap:
    """Per-cell RSRP on the layout grid plus the derived serving/handover/SINR/rate maps.

    Grids are indexed ``[iy, ix]`` like ``Layout``; ``C`` is the number of cells.

    Attributes:
        x: (nx,) cell-centre x coordinates [m], uniform spacing.
        y: (ny,) cell-centre y coordinates [m], same spacing.
        cell_names: the C cell names, in the order of the first axis of ``rsrp_dbm``.
        rsrp_dbm: (C, ny, nx) float32 RSRP per resource element [dBm].
        los: (C, ny, nx) bool, line of sight from the cell's antenna (all False if unknown,
            e.g. for imported measurements without antenna positions).
        serving_cell: (ny, nx) int32 index of the strongest cell.
        handover_region: (ny, nx) bool A3 ambiguity band (see ``derived``).
        handover_probability: (ny, nx) float32 soft version of it, in [0, 1].
        sinr_db: (ny, nx) float32 serving-cell SINR [dB] (full load).
        throughput_mbps: (ny, nx) float32 truncated-Shannon rate [Mbit/s].
        metadata: provenance and parameters (str, float or int values): ``scenario_hash``,
            ``version``, ``source`` ("model" or "csv"), ``model``, ``seed``,
            ``hysteresis_db``, ``a3_offset_db``, ``time_to_trigger_s``,
            ``measurement_noise_db``, ``noise_figure_db``, ...

    Arrays are made read-only on construction.
    """

    x: np.ndarray
    y: np.ndarray
    cell_names: tuple[str, ...]
    rsrp_dbm: np.ndarray
    los: np.ndarray
    serving_cell: np.ndarray
    handover_region: np.ndarray
    handover_probability: np.ndarray
    sinr_db: np.ndarray
    throughput_mbps: np.ndarray
    metadata: dict[str, str | float | int] = field(default_factory=dict)
    _lut: dict = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "cell_names", tuple(self.cell_names))
        object.__setattr__(self, "metadata", _clean_metadata(self.metadata))
        validate_fields({n: getattr(self, n) for n in (*_ARRAY_FIELDS, "cell_names",
                                                       "metadata")})
        for name in _ARRAY_FIELDS:
            getattr(self, name).setflags(write=False)
        ny, nx = self.shape
        res = float(self.x[1] - self.x[0])
        rsrp = np.ascontiguousarray(np.moveaxis(self.rsrp_dbm, 0, -1), dtype=np.float64)
        object.__setattr__(self, "_lut", {
            "x0": float(self.x[0]), "y0": float(self.y[0]), "inv": 1.0 / res,
            "nx": nx, "ny": ny,
            # (2, 1) columns for points given as (2, N) rows
            "origin": np.array([[float(self.x[0])], [float(self.y[0])]]),
            "f_max": np.array([[nx - 1.0], [ny - 1.0]]),
            "i_max": np.array([[nx - 2], [ny - 2]], dtype=np.intp),
            # points in [x0, x_last) x [y0, y_last) need no clamp; the margin [m] covers the
            # rounding of a caller's distance bound
            "inside": (float(self.x[0]) + 1e-9, float(self.x[-1]) - 1e-9,
                       float(self.y[0]) + 1e-9, float(self.y[-1]) - 1e-9),
            "rsrp": rsrp.reshape(ny * nx, -1),
            # one (ny * nx, 1) table per SAMPLED_MAPS entry
            **{name: getattr(self, name).astype(np.float64).reshape(ny * nx, 1)
               for name in SAMPLED_MAPS},
        })

    def __getstate__(self) -> dict:
        """Pickle without the patch tables built on first lookup (4x the map; rebuilt)."""
        state = dict(self.__dict__)
        state["_lut"] = {k: v for k, v in self._lut.items() if not k.startswith("corners_")}
        return state

    # ---------------------------------------------------------------- properties
    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(ny, nx)``."""
        return (self.y.shape[0], self.x.shape[0])

    @property
    def n_cells(self) -> int:
        return len(self.cell_names)

    @property
    def resolution(self) -> float:
        """Cell side [m]."""
        return float(self.x[1] - self.x[0])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the grid edges [m] (for imshow)."""
        h = 0.5 * self.resolution
        return (float(self.x[0] - h), float(self.x[-1] + h), float(self.y[0] - h),
                float(self.y[-1] + h))

    @property
    def serving_rsrp_dbm(self) -> np.ndarray:
        """(ny, nx) float32 RSRP of the strongest cell [dBm]."""
        return self.rsrp_dbm.max(axis=0)

    # ------------------------------------------------------------------ lookups
    def _corners(self, name: str) -> np.ndarray:
        """Bilinear patch table of ``_lut[name]`` (ny * nx, K): (4K, ny * nx) float64, column
        ``i`` = ``[a, c, b - a, d - c]`` (K rows each) for the patch whose lower-left centre
        has flat index ``i`` (a), with its right (b), upper (c) and upper-right (d)
        neighbours. One gather per lookup instead of four, into contiguous rows (numpy's
        fast loops; strided or transposed operands cost several times more per call at
        these sizes). The differences are the ones the interpolation would form, so
        results are bit-identical. Columns of the last grid column and row are never used
        (the patch index is clamped to ``nx - 2``, ``ny - 2``). Built on first use."""
        key = "corners_" + name
        table = self._lut.get(key)
        if table is None:
            v = self._lut[name]
            n, nx = v.shape[0], self._lut["nx"]
            pad = np.vstack([v, np.zeros((nx + 1, v.shape[1]))])
            a, b, c, d = pad[:n], pad[1:n + 1], pad[nx:n + nx], pad[nx + 1:n + nx + 1]
            table = np.ascontiguousarray(np.hstack([a, c, b - a, d - c]).T)
            table.setflags(write=False)
            self._lut[key] = table
        return table

    def _patches(self, xy_t: np.ndarray, clamp: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear patch of points ``xy_t`` (2, N) [m]: flat index (N,) of its lower-left
        cell centre and the fractions (2, N) ``(tx, ty)`` in [0, 1] inside it (clamped at
        the grid edge; ``clamp=False`` only for points known to be inside, see
        `rsrp_along`, where clamping changes nothing)."""
        lut = self._lut
        f = xy_t - lut["origin"]
        f *= lut["inv"]
        if clamp:  # plain ufuncs: np.clip costs several µs per call at these sizes
            np.maximum(f, 0.0, out=f)
            np.minimum(f, lut["f_max"], out=f)
        i2 = f.astype(np.intp)
        if clamp:
            np.minimum(i2, lut["i_max"], out=i2)
        t = f - i2
        i = i2[1] * lut["nx"]
        i += i2[0]
        return i, t

    def _interpolate(self, name: str, patch: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Bilinear values of table ``_lut[name]`` (ny * nx, K) in patches ``patch`` (N,)
        at fractions ``t`` (2, N): (K, N) float64, each
        ``(a + (b - a) tx) (1 - ty) + (c + (d - c) tx) ty``."""
        g = self._corners(name).take(patch, axis=1)  # (4K, N)
        k = g.shape[0] // 4
        low_high = g[2 * k:] * t[0]  # (2K, N): along x on the rows iy and iy + 1
        low_high += g[:2 * k]
        ty = t[1]
        return low_high[:k] * (1.0 - ty) + low_high[k:] * ty

    def _bilinear(self, name: str, xy: np.ndarray) -> np.ndarray:
        """``_lut[name]`` (ny * nx, K) at points ``xy`` (N, 2) or (2,) [m]: (N, K)."""
        lut = self._lut
        table = lut[name]
        nx, ny = lut["nx"], lut["ny"]
        xy = np.asarray(xy, dtype=np.float64)
        if xy.size == 2:  # fast scalar path: Python floats, one gather
            px, py = xy.reshape(2).tolist()
            fx = min(max((px - lut["x0"]) * lut["inv"], 0.0), nx - 1.0)
            fy = min(max((py - lut["y0"]) * lut["inv"], 0.0), ny - 1.0)
            ix = min(int(fx), nx - 2)
            iy = min(int(fy), ny - 2)
            tx, ty = fx - ix, fy - iy
            i = iy * nx + ix
            w = np.array([(1.0 - tx) * (1.0 - ty), tx * (1.0 - ty), (1.0 - tx) * ty, tx * ty])
            return (w @ table[[i, i + 1, i + nx, i + nx + 1]])[None, :]
        if xy.ndim == 1:
            xy = xy.reshape(1, 2)
        patch, t = self._patches(xy.T)
        return np.ascontiguousarray(self._interpolate(name, patch, t).T)

    def rsrp_along(self, xy_t: np.ndarray, within: tuple[float, float, float] | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
        """RSRP at N >= 2 points given as rows ``xy_t`` (2, N) [m] (an x row and a y row:
        the layout a decision's per-tick rows already have), cell-major, and the flat index
        of the bilinear patch each point lies in (lower-left cell centre ``iy * nx + ix``,
        the index of `camp_mujoco.radio.handover.a3_quiet_patches`).

        ``within = (x, y, r)`` [m] may state that every point is within ``r`` of
        ``(x, y)`` (a decision's start and its path length); when that disc is inside the
        grid's centres the edge clamp is skipped, as it would change nothing.

        Returns ``(rsrp (C, N) [dBm], patch (N,))``; ``rsrp.T`` is bit-identical to
        ``rsrp_at(xy_t.T)``."""
        clamp = True
        if within is not None:
            x, y, r = within
            lo_x, hi_x, lo_y, hi_y = self._lut["inside"]
            clamp = not (lo_x + r <= x <= hi_x - r and lo_y + r <= y <= hi_y - r)
        patch, t = self._patches(xy_t, clamp)
        return self._interpolate("rsrp", patch, t), patch

    def rsrp_points(self, xs: Sequence[float], ys: Sequence[float]) -> list[list[float]]:
        """RSRP of every cell at a few points ``(xs[i], ys[i])`` [m], given and returned as
        Python floats: one list of C values [dBm] per point, bit-identical to
        ``rsrp_along(np.array([xs, ys]))[0].T`` (`_patches` and `_interpolate` operation by
        operation, without numpy's per-call cost)."""
        lut = self._lut
        corners = self._corners("rsrp")  # (4C, P): rows a, c, b - a, d - c
        x0, y0, inv, nx, ny = lut["x0"], lut["y0"], lut["inv"], lut["nx"], lut["ny"]
        n_cells = corners.shape[0] // 4
        out = []
        for px, py in zip(xs, ys):
            fx = min(max((px - x0) * inv, 0.0), nx - 1.0)
            fy = min(max((py - y0) * inv, 0.0), ny - 1.0)
            ix, iy = min(int(fx), nx - 2), min(int(fy), ny - 2)
            tx, ty = fx - ix, fy - iy
            g = corners[:, iy * nx + ix].tolist()
            a, c, ba, dc = (g[j * n_cells:(j + 1) * n_cells] for j in range(4))
            wy = 1.0 - ty
            out.append([(ba[k] * tx + a[k]) * wy + (dc[k] * tx + c[k]) * ty
                        for k in range(n_cells)])
        return out

    def bilinear_patches(self, xy_t: np.ndarray, within: tuple | None = None,
                         cells: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The bilinear patch of each point of ``xy_t`` (2, ...) [m] (an x and a y array of
        any equal shape, e.g. (2, N) rows or the (2, N, S) samples of N paths; any
        strides), for `rsrp_in_patches` and `cell_rsrp_in_patches` (the first half of
        `rsrp_along`, the same numbers).

        ``within = (x, y, r)``, each a float or an (M,) array [m], may state that the points
        ``xy_t[:, j]`` lie within ``r[j]`` of ``(x[j], y[j])`` (M = ``xy_t.shape[1]``; a
        float: every point); the edge clamp is then applied only to the rows whose disc is
        not inside the grid's centres, as elsewhere it would change nothing.

        ``cells`` (int, broadcastable to ``xy_t.shape[1:]``) asks for the index
        ``cells * (ny * nx) + patch`` of `cell_rsrp_in_patches` instead of the patch.

        Returns ``(patch (...) intp, t (2, ...) float64)``, both C-contiguous: the flat
        index ``iy * nx + ix`` of each point's lower-left cell centre (the index of
        `camp_mujoco.radio.handover.a3_quiet_patches`) and its fractions ``(tx, ty)`` in
        [0, 1] inside the patch (clamped at the grid edge)."""
        lut = self._lut
        xy_t = np.asarray(xy_t, dtype=np.float64)
        if xy_t.ndim < 2 or xy_t.shape[0] != 2:
            raise ValueError(f"bilinear_patches: xy_t must have shape (2, ...), got "
                             f"{xy_t.shape}")
        column = (2,) + (1,) * (xy_t.ndim - 1)
        f = np.subtract(xy_t, lut["origin"].reshape(column), order="C")
        f *= lut["inv"]
        f_max = lut["f_max"].reshape(column)
        rows = self._clamped_rows(within, xy_t.shape[1])
        if rows is None:  # as _patches: plain ufuncs
            np.maximum(f, 0.0, out=f)
            np.minimum(f, f_max, out=f)
        elif rows.size:
            f[:, rows] = np.minimum(np.maximum(f[:, rows], 0.0), f_max)
        # floor(f) is int(f) for f >= 0 (a double holding an integer): the same patch and
        # fractions as _patches, without its int-float subtraction
        low = np.floor(f)
        if rows is None:
            np.minimum(low, f_max - 1.0, out=low)
        elif rows.size:
            low[:, rows] = np.minimum(low[:, rows], f_max - 1.0)
        t = np.subtract(f, low, out=f)
        # the flat index in floats (integers far below 2**53: exact), converted once
        index = low[1]
        index *= lut["nx"]
        index += low[0]
        if cells is not None:
            index += np.multiply(cells, lut["nx"] * lut["ny"], dtype=np.float64)
        return index.astype(np.intp), t

    def _clamped_rows(self, within: tuple | None, m: int) -> np.ndarray | None:
        """The rows of `bilinear_patches` whose points may need the edge clamp: None for
        all (no ``within``), else the (k,) indices of the discs ``(x, y, r)`` (floats or
        (m,) arrays [m]) that are not inside the grid's centres."""
        if within is None:
            return None
        x, y, r = within
        lo_x, hi_x, lo_y, hi_y = self._lut["inside"]
        if np.ndim(x) == np.ndim(y) == np.ndim(r) == 0:
            inside = lo_x + r <= x <= hi_x - r and lo_y + r <= y <= hi_y - r
            return np.arange(0) if inside else None
        out = np.subtract(x, r) < lo_x
        out |= np.add(x, r) > hi_x
        out |= np.subtract(y, r) < lo_y
        out |= np.add(y, r) > hi_y
        if out.shape != (m,):
            raise ValueError(f"bilinear_patches: within needs one disc per row ({m}), got "
                             f"shape {out.shape}")
        return out.nonzero()[0]

    def rsrp_in_patches(self, patch: np.ndarray, t: np.ndarray) -> np.ndarray:
        """RSRP of every cell at N points given by their `bilinear_patches` ``patch`` (N,)
        and fractions ``t`` (2, N): (C, N) float64 [dBm], cell-major; bit-identical to
        ``rsrp_along(xy_t)[0]`` of the same points."""
        return self._interpolate("rsrp", patch, t)

    def cell_rsrp_in_patches(self, index: np.ndarray, t: np.ndarray) -> np.ndarray:
        """RSRP of one cell per point, without interpolating the other cells.

        Args:
            index: (...) int ``c * (ny * nx) + patch``: the cell ``c`` wanted at each point
                and the point's `bilinear_patches` patch (the flat index of
                ``a3_quiet_patches(...).reshape(-1)``; `bilinear_patches` with ``cells``).
            t: (2, ...) the points' fractions from `bilinear_patches`.

        Returns:
            (...) float64 [dBm]: point ``i``'s value is bit-identical to
            ``rsrp_along(xy_t)[0][c_i, i]`` (the same operations on the same corner
            values, gathered from the (C * ny * nx,) map: contiguous operands for every
            operation, and a table a quarter of `_corners`'s)."""
        flat = self._lut.get("corners_cells_rsrp")
        if flat is None:
            flat = np.ascontiguousarray(self.rsrp_dbm, dtype=np.float64).reshape(-1)
            flat.setflags(write=False)
            self._lut["corners_cells_rsrp"] = flat  # derived: not pickled
        nx = self._lut["nx"]
        # the corners a, b (right), c (upper), d (upper right) of each point's patch: the
        # flat (C, ny, nx) map read at index, index + 1, index + nx, index + nx + 1 (never
        # past the cell's own grid: a patch starts at most at row ny - 2, column nx - 2)
        a = flat.take(index)
        low = flat[1:].take(index)
        low -= a  # b - a, as `_corners` forms it
        c = flat[nx:].take(index)
        high = flat[nx + 1:].take(index)
        high -= c  # d - c
        tx, ty = t[0], t[1]
        low *= tx
        low += a
        high *= tx
        high += c
        low *= 1.0 - ty
        high *= ty
        low += high
        return low

    def rsrp_at(self, xy: np.ndarray) -> np.ndarray:
        """Per-cell RSRP [dBm] at positions ``xy`` (N, 2) or (2,) [m]: (N, C) float64.

        Bilinear between cell centres, clamped at the grid edge."""
        return self._bilinear("rsrp", xy)

    def sample(self, name: str, xy: np.ndarray) -> np.ndarray:
        """A float map (one of ``SAMPLED_MAPS``) at positions ``xy`` (N, 2): (N,) float64.

        Bilinear, clamped at the grid edge. ``serving_rsrp_dbm`` interpolates the max-RSRP
        map (not the max of interpolated per-cell values)."""
        try:
            k = SAMPLED_MAPS.index(name)
        except ValueError:
            raise KeyError(f"unknown map {name!r}; expected one of {SAMPLED_MAPS}") from None
        return self._bilinear(SAMPLED_MAPS[k], xy)[:, 0]

    def serving_cell_at(self, xy: np.ndarray) -> np.ndarray:
        """(N,) int index of the strongest cell at ``xy`` (argmax of :meth:`rsrp_at`)."""
        return np.argmax(self.rsrp_at(xy), axis=1)

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict[str, object]:
        """Headline numbers of the map (over all grid cells, obstacles included)."""
        s = self.serving_rsrp_dbm.astype(np.float64)
        p5, p50, p95 = np.percentile(s, [5, 50, 95])
        return {
            "shape": self.shape,
            "resolution_m": self.resolution,
            "extent_m": self.extent,
            "n_cells": self.n_cells,
            "cells": self.cell_names,
            "rsrp_p5_dbm": float(p5),
            "rsrp_p50_dbm": float(p50),
            "rsrp_p95_dbm": float(p95),
            "handover_area_share": float(self.handover_region.mean()),
            "share_below_minus100_dbm": float((s < -100.0).mean()),
            "mean_throughput_mbps": float(self.throughput_mbps.astype(np.float64).mean()),
        }

    # -------------------------------------------------------------------- build
    @classmethod
    def from_rsrp(cls, x: np.ndarray, y: np.ndarray, cell_names: Sequence[str],
                  rsrp_dbm: np.ndarray, los: np.ndarray, config: RadioConfig,
                  subcarrier_spacing_hz: Sequence[float] | np.ndarray,
                  bandwidth_mhz: Sequence[float] | np.ndarray,
                  metadata: Mapping[str, str | float | int] | None = None) -> RadioMap:
        """Assemble a map from per-cell RSRP (C, ny, nx) [dBm], deriving all other maps with
        ``derive_maps`` and the handover/noise parameters of ``config``."""
        rsrp = np.asarray(rsrp_dbm, dtype=np.float32)
        derived = derive_maps(
            rsrp, hysteresis_db=config.hysteresis_db, a3_offset_db=config.a3_offset_db,
            measurement_noise_db=config.measurement_noise_db,
            noise_figure_db=config.noise_figure_db,
            subcarrier_spacing_hz=subcarrier_spacing_hz, bandwidth_mhz=bandwidth_mhz,
            max_spectral_efficiency=config.max_spectral_efficiency)
        meta: dict[str, str | float | int] = {
            "version": __version__,
            "hysteresis_db": float(config.hysteresis_db),
            "a3_offset_db": float(config.a3_offset_db),
            "time_to_trigger_s": float(config.time_to_trigger_s),
            "measurement_noise_db": float(config.measurement_noise_db),
            "noise_figure_db": float(config.noise_figure_db),
            "max_spectral_efficiency": float(config.max_spectral_efficiency),
        }
        meta.update(metadata or {})
        return cls(x=np.asarray(x, dtype=np.float64).copy(),
                   y=np.asarray(y, dtype=np.float64).copy(),
                   cell_names=tuple(cell_names), rsrp_dbm=rsrp,
                   los=np.asarray(los, dtype=bool), metadata=meta, **derived)

    @classmethod
    def build(cls, layout: Layout, base_stations: Sequence[BaseStation], config: RadioConfig,
              seed: int, scenario_hash: str = "") -> RadioMap:
        """Compute the radio map of ``base_stations`` in ``layout`` (see module docstring).

        Args:
            layout: the hall; its grid (``shape``, ``resolution``) is the map grid.
            base_stations: the gNB cells (unique names, at least one).
            config: propagation, shadowing and handover parameters.
            seed: non-negative int seeding the shadowing fields (see ``shadowing``).
            scenario_hash: provenance string stored in ``metadata``.

        Raises:
            PathLossRangeError: a cell centre farther than the model's maximum distance or a
                carrier outside 0.5..100 GHz.
            ValueError: no base station, duplicate names, negative seed.
        """
        bss = tuple(base_stations)
        if not bss:
            raise ValueError("at least one base station is needed")
        names = [b.name for b in bss]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate base-station names: {names}")
        if int(seed) != seed or seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {seed!r}")
        ny, nx = layout.shape
        res = float(layout.resolution)
        centres = layout.cell_centers().reshape(-1, 2)
        targets = np.column_stack([centres, np.full(len(centres), float(config.ue_height))])
        d_min = distance_range_m(config.model)[0]

        rsrp = np.empty((len(bss), ny, nx), dtype=np.float32)
        los = np.empty((len(bss), ny, nx), dtype=bool)
        for c, bs in enumerate(bss):
            src = np.asarray(bs.position, dtype=float)
            d3d = np.maximum(np.linalg.norm(targets - src, axis=1), d_min)
            chunk = max(64, _CROSSING_BUDGET // max(len(layout.obstacles), 1))
            k = np.concatenate([layout.count_crossings(src, targets[i:i + chunk])
                                for i in range(0, len(targets), chunk)])
            is_los = k == 0
            pl = path_loss_db(config.model, d3d, bs.carrier_ghz, is_los)
            pl = pl + config.penetration_loss_db * k
            sf = np.zeros(len(targets))
            if config.shadowing:
                for state in (True, False):
                    mask = is_los if state else ~is_los
                    if not mask.any():
                        continue  # fields are independent: skipping one changes no other
                    d_cor = (config.decorrelation_m if config.decorrelation_m is not None
                             else decorrelation_distance_m(config.model, state))
                    f = correlated_field((ny, nx), res, d_cor,
                                         field_generator(seed, cell_field_key(bs.name, state)))
                    sigma = float(shadow_fading_sigma_db(config.model, state))
                    sf[mask] = sigma * f.reshape(-1)[mask]
            gains = bs.antenna_gain_dbi + config.ue_antenna_gain_dbi
            rsrp[c] = (bs.tx_power_per_re_dbm + gains - pl - sf).reshape(ny, nx)
            los[c] = is_los.reshape(ny, nx)

        meta = {
            "source": "model",
            "scenario_hash": str(scenario_hash),
            "model": config.model,
            "seed": int(seed),
            "ue_height_m": float(config.ue_height),
            "penetration_loss_db": float(config.penetration_loss_db),
            "shadowing": int(bool(config.shadowing)),
            "decorrelation_m": (float(config.decorrelation_m)
                                if config.decorrelation_m is not None else "standard"),
            "resolution_m": res,
        }
        return cls.from_rsrp(layout.x_centers, layout.y_centers, names, rsrp, los, config,
                             subcarrier_spacing_hz=[b.subcarrier_spacing_hz for b in bss],
                             bandwidth_mhz=[b.occupied_bandwidth_mhz for b in bss],
                             metadata=meta)
