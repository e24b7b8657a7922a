"""Radio-map npz round trip and validation; CSV measurement import."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from camp_mujoco.radio import (
    CsvError,
    RadioConfig,
    RadioMap,
    RadioMapError,
    import_measurements_csv,
    load_radio_map,
    save_radio_map,
)
from camp_mujoco.radio.io import SCHEMA_VERSION

from radio_helpers import make_layout

ARRAYS = ("x", "y", "rsrp_dbm", "los", "serving_cell", "handover_region",
          "handover_probability", "sinr_db", "throughput_mbps")


@pytest.fixture
def radio_map(rack_layout, two_cells, config) -> RadioMap:
    return RadioMap.build(rack_layout, two_cells, config, seed=9, scenario_hash="h1")


def raw_arrays(rm: RadioMap) -> dict[str, np.ndarray]:
    d = {n: np.asarray(getattr(rm, n)).copy() for n in ARRAYS}
    d["schema_version"] = np.array(SCHEMA_VERSION, dtype=np.int64)
    d["cell_names"] = np.array(rm.cell_names)
    d["metadata_json"] = np.array([json.dumps(rm.metadata)])
    return d


def test_round_trip_is_exact(radio_map, tmp_path):
    path = save_radio_map(radio_map, tmp_path / "sub" / "m.radio.npz")
    assert sorted(p.name for p in path.parent.iterdir()) == ["m.radio.npz"]  # no temp left
    back = load_radio_map(path)
    for n in ARRAYS:
        a, b = getattr(radio_map, n), getattr(back, n)
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    assert back.cell_names == radio_map.cell_names
    assert back.metadata == radio_map.metadata
    np.testing.assert_array_equal(back.rsrp_at(np.array([[3.3, 4.4]])),
                                  radio_map.rsrp_at(np.array([[3.3, 4.4]])))
    with np.load(path, allow_pickle=False) as data:  # schema: no object arrays at all
        assert set(data.files) == {*ARRAYS, "schema_version", "cell_names", "metadata_json"}


def test_save_overwrites_atomically(radio_map, tmp_path):
    p = tmp_path / "m.npz"
    p.write_text("old")
    save_radio_map(radio_map, p)
    assert load_radio_map(p).metadata["seed"] == 9
    assert [q.name for q in tmp_path.iterdir()] == ["m.npz"]


def mutate(name, value):
    def f(d):
        if value is None:
            del d[name]
        else:
            d[name] = value(d[name]) if callable(value) else value
    return f


def with_nan(a):
    a = a.copy()
    a.flat[3] = np.nan
    return a


def with_inf(a):
    a = a.copy()
    a.flat[0] = np.inf
    return a


BAD = {
    "missing": ("sinr_db", mutate("sinr_db", None), "missing field 'sinr_db'"),
    "shape": ("rsrp_dbm", mutate("rsrp_dbm", lambda a: a[:, :, :-1]), r"shape \(2, 40, 59\)"),
    "dtype": ("los", mutate("los", lambda a: a.astype(np.float32)), "dtype float32"),
    "object": ("cell_names", mutate("cell_names", lambda a: np.array(list(a), dtype=object)),
               "pickle"),
    "nan": ("sinr_db", mutate("sinr_db", with_nan), "non-finite value nan"),
    "inf": ("rsrp_dbm", mutate("rsrp_dbm", with_inf), "non-finite value inf"),
    "version": ("schema_version", mutate("schema_version", np.array(2)),
                "unknown schema version"),
    "no_version": ("schema_version", mutate("schema_version", None), "missing field"),
    "metadata": ("metadata_json", mutate("metadata_json", np.array(["{not json"])), "JSON"),
    "serving": ("serving_cell", mutate("serving_cell", lambda a: a + 5), "value 5"),
    "x_spacing": ("x", mutate("x", lambda a: a ** 1.01), "uniformly"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_npz_raises_naming_file_and_field(radio_map, tmp_path, case):
    field, change, match = BAD[case]
    d = raw_arrays(radio_map)
    change(d)
    path = tmp_path / f"{case}.npz"
    np.savez(path, **d)
    with pytest.raises(RadioMapError, match=match) as e:
        load_radio_map(path)
    assert f"'{field}'" in str(e.value) and str(path) in str(e.value)


@pytest.mark.parametrize("content", [b"this is not a zip file at all", b"PK\x03\x04garbage"])
def test_not_a_zip_raises(tmp_path, content):
    path = tmp_path / "bad.npz"
    path.write_bytes(content)
    with pytest.raises(RadioMapError, match="bad.npz"):
        load_radio_map(path)


def test_truncated_file_raises(radio_map, tmp_path):
    path = save_radio_map(radio_map, tmp_path / "m.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(RadioMapError, match="m.npz"):
        load_radio_map(path)


def test_npy_instead_of_npz_raises(tmp_path):
    path = tmp_path / "a.npz"
    with open(path, "wb") as f:
        np.save(f, np.zeros(3))
    with pytest.raises(RadioMapError, match="not an .npz"):
        load_radio_map(path)


def test_missing_file_raises_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_radio_map(tmp_path / "nope.npz")


# ------------------------------------------------------------------ CSV import
def field_a(x, y):
    return -60.0 - 0.8 * x - 0.3 * y


def field_b(x, y):
    return -90.0 + 0.7 * x + 0.1 * y


def write_csv(path: Path, rows, header="x,y,cell_id,rsrp_dbm") -> Path:
    path.write_text(header + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


def grid_points(f, cell, xs, ys):
    return [(x, y, cell, round(f(x, y), 6)) for x in xs for y in ys]


def test_csv_recovers_a_linear_field(tmp_path):
    layout = make_layout(30.0, 20.0, 1.0)
    rng = np.random.default_rng(0)
    inner = rng.uniform([0, 0], [30, 20], size=(40, 2))
    corners = [(0, 0), (30, 0), (0, 20), (30, 20)]
    pts = [(*p, "a", field_a(*p)) for p in [*corners, *inner]]
    pts += [(*p, 1, field_b(*p)) for p in [*corners, *inner[:10]]]  # integer id for cell b
    path = write_csv(tmp_path / "m.csv", pts)
    rm = import_measurements_csv(path, layout, ["a", "b"], config=RadioConfig(hysteresis_db=2.0))
    xx, yy = np.meshgrid(layout.x_centers, layout.y_centers)
    np.testing.assert_allclose(rm.rsrp_dbm[0], field_a(xx, yy), atol=1e-3)
    np.testing.assert_allclose(rm.rsrp_dbm[1], field_b(xx, yy), atol=1e-3)
    # derived maps by the same code as build: the documented band, argmax serving cell
    r = np.sort(rm.rsrp_dbm.astype(np.float64), axis=0)
    np.testing.assert_array_equal(rm.handover_region, r[1] - r[0] <= 2.0)
    np.testing.assert_array_equal(rm.serving_cell, np.argmax(rm.rsrp_dbm, axis=0))
    assert rm.handover_region.any() and not rm.los.any()
    assert rm.metadata["source"] == "csv" and rm.metadata["n_points"] == len(pts)


def test_csv_nearest_outside_the_hull(tmp_path):
    layout = make_layout(20.0, 20.0, 1.0)
    pts = [(8, 8, "a", -70), (12, 8, "a", -74), (10, 12, "a", -72)]
    rm = import_measurements_csv(write_csv(tmp_path / "m.csv", pts), layout, ["a"])
    assert rm.rsrp_dbm[0, 0, 0] == pytest.approx(-70)  # (0.5, 0.5): nearest is (8, 8)
    assert rm.rsrp_dbm[0, 0, -1] == pytest.approx(-74)
    assert rm.rsrp_dbm[0, -1, 10] == pytest.approx(-72)
    # (10.5, 9.5) is inside the triangle: linear (planar) interpolation
    assert rm.rsrp_dbm[0, 9, 10] == pytest.approx(_plane(10.5, 9.5), abs=1e-3)


def _plane(x, y):
    """The plane through the three measured points (8,8,-70), (12,8,-74), (10,12,-72)."""
    a = np.array([[8, 8, 1], [12, 8, 1], [10, 12, 1]], float)
    c = np.linalg.solve(a, [-70, -74, -72])
    return c[0] * x + c[1] * y + c[2]


def test_csv_with_base_stations_gives_los_and_extra_columns_ignored(tmp_path, rack_layout,
                                                                    two_cells):
    pts = grid_points(field_a, "west", [0, 15, 30], [0, 20]) + grid_points(
        field_b, "east", [0, 15, 30], [0, 20])
    path = tmp_path / "m.csv"
    path.write_text("time,x,y,cell_id,rsrp_dbm\n" + "".join(f"0.1,{x},{y},{c},{v}\n"
                                                            for x, y, c, v in pts))
    rm = import_measurements_csv(path, rack_layout, ["west", "east"], base_stations=two_cells)
    ref = RadioMap.build(rack_layout, two_cells, RadioConfig(shadowing=False), seed=0)
    np.testing.assert_array_equal(rm.los, ref.los)


BAD_CSV = {
    "non_numeric": ("1,2,a,-70\n3,4,a,-71\nx5,5,a,-72\n", 4, "'x'", "not a number"),
    "nan": ("1,2,a,-70\n3,4,a,nan\n", 3, "'rsrp_dbm'", "finite"),
    "outside": ("1,2,a,-70\n3,25,a,-71\n", 3, "'y'", "outside the hall"),
    "negative": ("-0.5,2,a,-70\n", 2, "'x'", "outside the hall"),
    "unknown_cell": ("1,2,a,-70\n1,2,zz,-70\n", 3, "'cell_id'", "unknown cell id"),
    "bad_index": ("1,2,a,-70\n1,2,7,-70\n", 3, "'cell_id'", "unknown cell id"),
    "short_row": ("1,2,a,-70\n1,2\n", 3, None, "fields"),
    # issue #15 item 12
    "500 dBm": ("1,2,a,-70\n3,4,a,500\n", 3, "'rsrp_dbm'", "reporting range"),
    "1e30": ("1,2,a,-70\n3,4,a,1e30\n", 3, "'rsrp_dbm'", "reporting range"),
    "conflicting duplicate": ("1,2,a,-70\n3,4,a,-71\n1,2,a,-75\n", 4, "'rsrp_dbm'",
                              "conflicts with line 2"),
}


@pytest.mark.parametrize("case", sorted(BAD_CSV))
def test_bad_csv_rows_raise_with_line_number(tmp_path, case):
    body, line, column, match = BAD_CSV[case]
    path = tmp_path / "bad.csv"
    path.write_text("x,y,cell_id,rsrp_dbm\n" + body)
    with pytest.raises(CsvError, match=match) as e:
        import_measurements_csv(path, make_layout(), ["a", "b"])
    assert e.value.line == line and f"line {line}" in str(e.value)
    assert str(path) in str(e.value)
    if column:
        assert column in str(e.value)
    assert isinstance(e.value, RadioMapError)


def test_csv_missing_column_and_empty_file(tmp_path):
    path = write_csv(tmp_path / "a.csv", [(1, 2, "a")], header="x,y,cell_id")
    with pytest.raises(CsvError, match="'rsrp_dbm'.*missing column") as e:
        import_measurements_csv(path, make_layout(), ["a"])
    assert e.value.line == 1
    empty = tmp_path / "e.csv"
    empty.write_text("")
    with pytest.raises(CsvError, match="header"):
        import_measurements_csv(empty, make_layout(), ["a"])


def test_csv_cell_with_too_few_or_collinear_points(tmp_path):
    pts = [(1, 1, "a", -70), (5, 1, "a", -71), (1, 5, "a", -72), (2, 2, "b", -80),
           (3, 3, "b", -81)]
    with pytest.raises(CsvError, match="'b'.*2 measurement points"):
        import_measurements_csv(write_csv(tmp_path / "f.csv", pts), make_layout(), ["a", "b"])
    pts.append((4, 4, "b", -82))  # three collinear points
    with pytest.raises(CsvError, match="'b'.*degenerate"):
        import_measurements_csv(write_csv(tmp_path / "g.csv", pts), make_layout(), ["a", "b"])
    with pytest.raises(CsvError, match="'c'.*0 measurement points"):
        import_measurements_csv(write_csv(tmp_path / "h.csv", pts[:3]), make_layout(),
                                ["a", "c"])


def test_csv_with_an_excel_bom_and_repeated_rows(tmp_path):
    """Issue #15 item 12: a UTF-8 BOM was rejected; exact repetitions count once."""
    layout = make_layout(20.0, 20.0, 1.0)
    rows = "8,8,a,-70\n12,8,a,-74\n10,12,a,-72\n8,8,a,-70\n"
    path = tmp_path / "excel.csv"
    path.write_bytes("\ufeffx,y,cell_id,rsrp_dbm\n".encode("utf-8") + rows.encode())
    rm = import_measurements_csv(path, layout, ["a"])
    assert rm.metadata["n_points"] == 3
    assert rm.rsrp_dbm[0, 9, 10] == pytest.approx(_plane(10.5, 9.5), abs=1e-3)


def test_latin1_csv_names_the_line(tmp_path):
    """Issue #15 item 9: a Latin-1 CSV raised UnicodeDecodeError."""
    path = tmp_path / "latin1.csv"
    path.write_bytes("x,y,cell_id,rsrp_dbm\n1,2,a,-70\n3,4,Zelle_\u00e4,-71\n".encode("latin-1"))
    with pytest.raises(CsvError, match="not UTF-8") as e:
        import_measurements_csv(path, make_layout(), ["a"])
    assert e.value.line == 3 and str(path) in str(e.value)


def test_dense_import_merges_points_per_grid_cell(tmp_path):
    """Many points per grid cell are merged before the interpolation (10^6 rows took 6.5 min
    in griddata); a plane is still recovered, and the time stays small."""
    import time

    layout = make_layout(20.0, 10.0, 0.5)
    rng = np.random.default_rng(1)
    xy = rng.uniform([0, 0], [20, 10], size=(100_000, 2))
    xy[:4] = [(0, 0), (20, 0), (0, 10), (20, 10)]
    path = tmp_path / "dense.csv"
    path.write_text("x,y,cell_id,rsrp_dbm\n" + "".join(
        f"{x!r},{y!r},a,{field_a(x, y)!r}\n" for x, y in xy.tolist()))
    start = time.perf_counter()
    rm = import_measurements_csv(path, layout, ["a"], progress=False)
    seconds = time.perf_counter() - start
    xx, yy = np.meshgrid(layout.x_centers, layout.y_centers)
    # a plane stays one inside; at the hull's edge (corner cells) nearest-neighbour fills in
    np.testing.assert_allclose(rm.rsrp_dbm[0, 1:-1, 1:-1], field_a(xx, yy)[1:-1, 1:-1], atol=1e-3)
    np.testing.assert_allclose(rm.rsrp_dbm[0], field_a(xx, yy), atol=0.05)
    assert seconds < 20.0, seconds
