"""Radio-map files (.npz) and import of measured RSRP (CSV).

NPZ schema, version 1 (``np.savez_compressed``; no object arrays, loadable with
``allow_pickle=False``):

======================  ========  ============  ==============================================
array                   dtype     shape         meaning
======================  ========  ============  ==============================================
schema_version          int64     ()            1
x                       float64   (nx,)         cell-centre x [m], uniform, increasing
y                       float64   (ny,)         cell-centre y [m], same spacing
cell_names              <U        (C,)          cell names, order of the first RSRP axis
rsrp_dbm                float32   (C, ny, nx)   RSRP per resource element [dBm]
los                     bool      (C, ny, nx)   line of sight per cell
serving_cell            int32     (ny, nx)      strongest cell index, 0..C-1
handover_region         bool      (ny, nx)      A3 ambiguity band (see ``derived``)
handover_probability    float32   (ny, nx)      soft band, [0, 1]
sinr_db                 float32   (ny, nx)      serving-cell SINR [dB]
throughput_mbps         float32   (ny, nx)      truncated-Shannon rate [Mbit/s]
metadata_json           <U        (1,)          JSON object: str -> str | float | int
======================  ========  ============  ==============================================

Float arrays must be finite. :func:`load_radio_map` raises
:class:`~camp_mujoco.radio.errors.RadioMapError` naming the file and the field for: a file
that is not a zip/npz or is corrupt, a missing field, an object (pickled) array, a wrong
dtype or shape, a NaN/inf, an unknown schema version, bad metadata JSON. A missing file
raises ``FileNotFoundError``.

Measured maps: :func:`import_measurements_csv` reads ``x, y, cell_id, rsrp_dbm`` rows (see
its docstring), interpolates each cell's points onto the layout grid with
``scipy.interpolate.griddata`` - linear (Delaunay) inside the convex hull of that cell's
points, nearest measured point outside it - and derives all other maps with the same
``derive_maps`` as the model-based builder.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import zipfile
import zlib
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.interpolate import griddata
from scipy.spatial import QhullError
from tqdm.auto import tqdm

from camp_mujoco.radio.config import BaseStation, RadioConfig
from camp_mujoco.radio.errors import CsvError, RadioMapError
from camp_mujoco.radio.radiomap import RadioMap, validate_fields
from camp_mujoco.files.atomic import atomic_path
from camp_mujoco.files.npz import npz_problem
from camp_mujoco.world.layout import Layout

__all__ = ["SCHEMA_VERSION", "save_radio_map", "load_radio_map", "import_measurements_csv",
           "CSV_COLUMNS"]

SCHEMA_VERSION = 1
_ARRAYS = ("x", "y", "rsrp_dbm", "los", "serving_cell", "handover_region",
           "handover_probability", "sinr_db", "throughput_mbps")
#: Required CSV header columns.
CSV_COLUMNS = ("x", "y", "cell_id", "rsrp_dbm")
#: Accepted measured RSRP [dBm]: the SS-RSRP reporting range of TS 38.133 Table 10.1.6.1-1.
RSRP_RANGE_DBM = (-156.0, -31.0)


def save_radio_map(radio_map: RadioMap, path: str | os.PathLike) -> Path:
    """Write ``radio_map`` to ``path`` (.npz, schema above) atomically; returns the path.

    The archive is written to a temporary file in the same directory and moved into place
    with ``os.replace``, so readers never see a partial file."""
    path = Path(path)
    arrays = {name: np.asarray(getattr(radio_map, name)) for name in _ARRAYS}
    arrays["schema_version"] = np.array(SCHEMA_VERSION, dtype=np.int64)
    arrays["cell_names"] = np.array(radio_map.cell_names, dtype=str)
    arrays["metadata_json"] = np.array([json.dumps(radio_map.metadata, sort_keys=True)],
                                       dtype=str)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
    return path


def _read_field(data: np.lib.npyio.NpzFile, name: str, src: str) -> np.ndarray:
    if name not in data.files:
        raise RadioMapError(f"{src}: missing field {name!r}")
    try:
        return data[name]
    except ValueError as e:  # object arrays need pickle, refused with allow_pickle=False
        raise RadioMapError(f"{src}: field {name!r} cannot be read without pickle "
                            f"(object array?): {e}") from e
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as e:
        raise RadioMapError(f"{src}: field {name!r} is corrupt: {e}") from e


def load_radio_map(path: str | os.PathLike) -> RadioMap:
    """Read and validate a radio map written by :func:`save_radio_map`.

    Raises:
        FileNotFoundError: no such file.
        RadioMapError: any schema violation (message names file and field).
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise FileNotFoundError(f"radio map {src} not found")
    problem = npz_problem(path)
    if problem:
        raise RadioMapError(f"{src}: unreadable radio map: {problem}")
    try:
        data = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
        raise RadioMapError(f"{src}: not a readable .npz radio map: {e}") from e
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise RadioMapError(f"{src}: not an .npz archive (a single {type(data).__name__})")
    with data:
        version = _read_field(data, "schema_version", src)
        if version.shape != () or version.dtype.kind not in "iu":
            raise RadioMapError(f"{src}: field 'schema_version' must be an int scalar, got "
                                f"dtype {version.dtype} shape {version.shape}")
        if int(version) != SCHEMA_VERSION:
            raise RadioMapError(f"{src}: field 'schema_version' is {int(version)}, this "
                                f"version reads {SCHEMA_VERSION} (unknown schema version)")
        fields: dict[str, object] = {name: _read_field(data, name, src) for name in _ARRAYS}
        names = _read_field(data, "cell_names", src)
        if names.dtype.kind != "U" or names.ndim != 1:
            raise RadioMapError(f"{src}: field 'cell_names' must be a 1-D str array, got "
                                f"dtype {names.dtype} shape {names.shape}")
        fields["cell_names"] = tuple(str(n) for n in names)
        meta_arr = _read_field(data, "metadata_json", src)
        if meta_arr.dtype.kind != "U" or meta_arr.shape != (1,):
            raise RadioMapError(f"{src}: field 'metadata_json' must be a (1,) str array, got "
                                f"dtype {meta_arr.dtype} shape {meta_arr.shape}")
    try:
        meta = json.loads(str(meta_arr[0]))
    except json.JSONDecodeError as e:
        raise RadioMapError(f"{src}: field 'metadata_json' is not valid JSON: {e}") from e
    if not isinstance(meta, dict) or not all(
            isinstance(k, str) and isinstance(v, (str, int, float)) and not isinstance(v, bool)
            for k, v in meta.items()):
        raise RadioMapError(f"{src}: field 'metadata_json' must be an object of str -> "
                            f"str | int | float, got {str(meta_arr[0])[:200]!r}")
    fields["metadata"] = meta
    validate_fields(fields, source=src)
    return RadioMap(**fields)


def _read_utf8(path: Path) -> str:
    """The text of a CSV file: UTF-8, with or without the byte-order mark Excel writes;
    other encodings are a `CsvError` naming the line of the first bad byte."""
    if not path.is_file():
        raise FileNotFoundError(f"measurement file {path} not found")
    data = path.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise CsvError(path, f"not UTF-8 text (byte 0x{data[exc.start]:02x}); save it as "
                       "UTF-8", line=line) from None


def _bin_per_cell(points: np.ndarray, layout: Layout) -> np.ndarray:
    """(M, 3) [x, y, rsrp]: the points of each grid cell merged into one at their mean
    position and mean RSRP [dB]. Points in distinct cells pass unchanged, so sparse drive
    tests interpolate as before, while a dense one (10^6 rows) triangulates at most one
    point per cell: seconds instead of minutes in ``griddata``."""
    ny, nx = layout.shape
    iy, ix = layout.to_cell(points[:, :2]).T
    flat = iy * nx + ix
    if len(np.unique(flat)) == len(flat):
        return points
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    return np.stack([np.bincount(inverse, weights=points[:, k]) / counts for k in range(3)],
                    axis=1)


def _default_cell() -> BaseStation:
    return BaseStation("default", 0.0, 0.0, 1.0)


def import_measurements_csv(path: str | os.PathLike, layout: Layout, cell_names: Sequence[str],
                            *, config: RadioConfig | None = None,
                            base_stations: Sequence[BaseStation] | None = None,
                            scenario_hash: str = "", progress: bool | None = None) -> RadioMap:
    """Build a radio map from measured RSRP points.

    CSV format: a header row naming at least the columns ``x``, ``y`` (position [m], inside
    the hall ``[0, width] x [0, depth]``), ``cell_id`` (a name from ``cell_names``, or else
    an integer index into it) and ``rsrp_dbm`` (finite [dBm]); other columns are ignored,
    blank lines skipped. Every cell needs at least 3 non-collinear points.

    Args:
        path: the CSV file.
        layout: gives the target grid.
        cell_names: the C cells, in map order.
        config: handover and noise parameters for the derived maps (default RadioConfig()).
        base_stations: optional cells with these names; if given, their positions give the
            LOS maps (ray casting at ``config.ue_height``) and their bandwidth / n_prb the
            SINR noise and throughput. Otherwise LOS is all False and the BaseStation
            defaults (100 MHz, 273 PRB) are used.
        scenario_hash: provenance, stored in ``metadata``.
        progress: a bar over the rows (None: for files of 100 000 rows or more; about
            30 s per million rows on this 2-core machine).

    Raises:
        CsvError: not UTF-8 (a BOM is fine), missing file header/columns, non-numeric or
            non-finite value, an RSRP outside -156..-31 dBm, a point outside the hall, an
            unknown cell id, the same point and cell measured twice with different values
            (with line number, column and value); a cell with fewer than 3 (or only
            collinear) points.

    Points of one cell that fall in the same grid cell are merged (mean position, mean
    RSRP in dB) before the linear interpolation, which keeps a 10^6-row import to seconds.
    """
    config = RadioConfig() if config is None else config
    names = tuple(cell_names)
    if not names or len(set(names)) != len(names):
        raise ValueError(f"cell_names must be non-empty and unique, got {names!r}")
    index = {n: i for i, n in enumerate(names)}
    pts: list[list[tuple[float, float, float]]] = [[] for _ in names]
    path = Path(path)
    text = _read_utf8(path)
    reader = csv.reader(io.StringIO(text, newline=""))
    seen: dict[tuple[int, float, float], tuple[float, int]] = {}
    header = next(reader, None)
    if header is None:
        raise CsvError(path, "empty file (a header row x,y,cell_id,rsrp_dbm is required)",
                       line=1)
    header = [h.strip() for h in header]
    for col in CSV_COLUMNS:
        if col not in header:
            raise CsvError(path, f"missing column (header is {header})", line=1, column=col)
    pos = {col: header.index(col) for col in CSV_COLUMNS}
    rows = text.count("\n")
    bar = tqdm(reader, total=rows, unit="row", desc=path.name, mininterval=1.0,
               disable=(rows < 100_000) if progress is None else not progress)
    for row in bar:
        line = reader.line_num
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) < len(header):
            raise CsvError(path, f"{len(row)} fields, header has {len(header)}", line=line)
        vals = {}
        for col in ("x", "y", "rsrp_dbm"):
            raw = row[pos[col]].strip()
            try:
                v = float(raw)
            except ValueError:
                raise CsvError(path, "not a number", line, col, raw) from None
            if not math.isfinite(v):
                raise CsvError(path, "not a finite number", line, col, raw)
            vals[col] = v
        lo, hi = RSRP_RANGE_DBM
        if not lo <= vals["rsrp_dbm"] <= hi:
            raise CsvError(path, f"RSRP outside the NR reporting range {lo:g}..{hi:g} dBm "
                           "(TS 38.133)", line, "rsrp_dbm", row[pos["rsrp_dbm"]].strip())
        for col, hi in (("x", layout.width), ("y", layout.depth)):
            if not 0.0 <= vals[col] <= hi:
                raise CsvError(path, f"point outside the hall (0..{hi:g} m)", line, col,
                               row[pos[col]].strip())
        raw_id = row[pos["cell_id"]].strip()
        c = index.get(raw_id)
        if c is None:
            try:
                c = int(raw_id)
            except ValueError:
                c = -1
            if not 0 <= c < len(names):
                raise CsvError(path, f"unknown cell id (cells: {names})", line, "cell_id",
                               raw_id)
        key = (c, vals["x"], vals["y"])
        if key in seen:
            first_rsrp, first_line = seen[key]
            if first_rsrp != vals["rsrp_dbm"]:
                raise CsvError(path, f"conflicts with line {first_line}: the same point and "
                               f"cell measured {first_rsrp:g} dBm there", line, "rsrp_dbm",
                               row[pos["rsrp_dbm"]].strip())
            continue  # an exact repetition adds nothing
        seen[key] = (vals["rsrp_dbm"], line)
        pts[c].append((vals["x"], vals["y"], vals["rsrp_dbm"]))

    centres = layout.cell_centers()
    ny, nx = layout.shape
    rsrp = np.empty((len(names), ny, nx), dtype=np.float32)
    for c, (name, p) in enumerate(zip(names, pts)):
        if len(p) < 3:
            raise CsvError(path, f"cell has {len(p)} measurement points, at least 3 needed",
                           column="cell_id", value=name)
        a = _bin_per_cell(np.asarray(p), layout)
        try:
            grid = griddata(a[:, :2], a[:, 2], centres, method="linear")
        except QhullError as e:
            raise CsvError(path, f"points of the cell are degenerate (collinear?): "
                           f"{str(e).splitlines()[0]}", column="cell_id", value=name) from None
        holes = np.isnan(grid)
        if holes.any():
            grid[holes] = griddata(a[:, :2], a[:, 2], centres[holes], method="nearest")
        rsrp[c] = grid

    default = _default_cell()
    if base_stations is not None:
        by_name = {b.name: b for b in base_stations}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise ValueError(f"base_stations lack the cells {missing}")
        cells = [by_name[n] for n in names]
        targets = np.column_stack([centres.reshape(-1, 2),
                                   np.full(ny * nx, float(config.ue_height))])
        los = np.stack([layout.line_of_sight(np.asarray(b.position, float), targets)
                        .reshape(ny, nx) for b in cells])
    else:
        cells = [default] * len(names)
        los = np.zeros((len(names), ny, nx), dtype=bool)
    meta = {"source": "csv", "csv_file": path.name, "scenario_hash": str(scenario_hash),
            "n_points": int(sum(len(p) for p in pts)), "resolution_m": float(layout.resolution),
            "interpolation": "per-cell means, griddata linear, nearest outside hull"}
    return RadioMap.from_rsrp(layout.x_centers, layout.y_centers, names, rsrp, los, config,
                              subcarrier_spacing_hz=[b.subcarrier_spacing_hz for b in cells],
                              bandwidth_mhz=[b.occupied_bandwidth_mhz for b in cells],
                              metadata=meta)
