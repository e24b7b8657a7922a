"""RadioMap.build and the derived maps, checked against the formulas recomputed here."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import norm

import camp_mujoco
from camp_mujoco.radio import (
    SAMPLED_MAPS,
    BaseStation,
    PathLossRangeError,
    RadioConfig,
    RadioMap,
    RadioMapError,
    path_loss_db,
)
from camp_mujoco.world.layout import Box

from radio_helpers import make_layout

lg = math.log10


SE_NR = 8 * 948 / 1024  # 256QAM, rate 948/1024 (TS 38.214 Table 5.1.3.1-2, MCS 27)
OCCUPIED_MHZ = 12 * 273 * 30e3 / 1e6  # 98.28 MHz of the default 100 MHz channel


def noise_per_re_dbm(bs: BaseStation, nf: float) -> float:
    assert (bs.bandwidth_mhz, bs.n_prb) == (100.0, 273)  # 30 kHz subcarriers
    return -174.0 + 10 * lg(30e3) + nf


@pytest.fixture
def built(rack_layout, two_cells, config) -> RadioMap:
    return RadioMap.build(rack_layout, two_cells, config, seed=5, scenario_hash="abc")


def test_fields_shapes_dtypes_and_metadata(built, rack_layout):
    ny, nx = rack_layout.shape
    assert built.shape == (ny, nx) == (40, 60)
    assert built.cell_names == ("west", "east") and built.n_cells == 2
    assert built.rsrp_dbm.shape == built.los.shape == (2, ny, nx)
    assert built.rsrp_dbm.dtype == np.float32 and built.los.dtype == bool
    for name in ("handover_probability", "sinr_db", "throughput_mbps"):
        assert getattr(built, name).shape == (ny, nx)
        assert getattr(built, name).dtype == np.float32
    np.testing.assert_array_equal(built.x, rack_layout.x_centers)
    np.testing.assert_array_equal(built.y, rack_layout.y_centers)
    assert built.resolution == 0.5
    assert built.extent == (0.0, 30.0, 0.0, 20.0)
    m = built.metadata
    assert m["scenario_hash"] == "abc" and m["seed"] == 5 and m["model"] == "InF-DL"
    assert m["version"] == camp_mujoco.__version__
    assert m["hysteresis_db"] == 3.0 and m["a3_offset_db"] == 0.0
    assert all(isinstance(v, (str, int, float)) for v in m.values())


def test_arrays_are_read_only(built):
    with pytest.raises(ValueError):
        built.rsrp_dbm[0, 0, 0] = 0.0


def test_metadata_is_normalised_or_rejected(built):
    fields = {n: getattr(built, n) for n in ("x", "y", "cell_names", "rsrp_dbm", "los",
                                             "serving_cell", "handover_region",
                                             "handover_probability", "sinr_db",
                                             "throughput_mbps")}
    rm = RadioMap(**fields, metadata={"a": np.float32(1.5), "b": True})
    assert rm.metadata == {"a": 1.5, "b": 1} and type(rm.metadata["a"]) is float
    with pytest.raises(RadioMapError, match="metadata"):
        RadioMap(**fields, metadata={"a": [1, 2]})
    with pytest.raises(RadioMapError, match="'rsrp_dbm' has dtype float64"):
        RadioMap(**{**fields, "rsrp_dbm": fields["rsrp_dbm"].astype(np.float64)})


def test_rsrp_range_and_serving_cell(built):
    assert -140 < built.rsrp_dbm.min() and built.rsrp_dbm.max() < -40
    np.testing.assert_array_equal(built.serving_cell, np.argmax(built.rsrp_dbm, axis=0))
    np.testing.assert_array_equal(built.serving_rsrp_dbm, built.rsrp_dbm.max(axis=0))
    # the west cell serves the west edge, the east cell the east edge
    assert (built.serving_cell[:, :4] == 0).all() and (built.serving_cell[:, -4:] == 1).all()


def test_deterministic_and_seed_dependent(rack_layout, two_cells, config, built):
    again = RadioMap.build(rack_layout, two_cells, config, seed=5)
    np.testing.assert_array_equal(again.rsrp_dbm, built.rsrp_dbm)
    other = RadioMap.build(rack_layout, two_cells, config, seed=6)
    assert not np.allclose(other.rsrp_dbm, built.rsrp_dbm)
    # a cell's field depends on its name and the seed only, not on the other cells
    alone = RadioMap.build(rack_layout, two_cells[:1], config, seed=5)
    np.testing.assert_array_equal(alone.rsrp_dbm[0], built.rsrp_dbm[0])


def test_rsrp_without_shadowing_equals_hand_formula(rack_layout, two_cells):
    cfg = RadioConfig(model="InF-DL", shadowing=False, penetration_loss_db=6.0,
                      ue_antenna_gain_dbi=2.0)
    cells = [replace(two_cells[0], antenna_gain_dbi=5.0), two_cells[1]]
    rm = RadioMap.build(rack_layout, cells, cfg, seed=0)
    bs = cells[0]
    for iy, ix in [(20, 2), (20, 16), (2, 30), (20, 30)]:  # LOS, behind the rack, ...
        x, y = rm.x[ix], rm.y[iy]
        d = math.sqrt((x - bs.x) ** 2 + (y - bs.y) ** 2 + (bs.height - 0.5) ** 2)
        los = bool(rm.los[0, iy, ix])
        pl = float(path_loss_db("InF-DL", d, 3.5, los)) + (0.0 if los else 6.0)
        expected = 24.0 - 10 * lg(12 * 273) + 5.0 + 2.0 - pl
        assert rm.rsrp_dbm[0, iy, ix] == pytest.approx(expected, abs=1e-4)
    assert rm.los[0, 20, 2] and not rm.los[0, 20, 16]


def test_los_near_gnb_stronger_than_nlos_behind_rack(rack_layout, two_cells):
    cfg = RadioConfig(model="InF-DL", shadowing=False)
    rm = RadioMap.build(rack_layout, two_cells[:1], cfg, seed=0)
    xy = rack_layout.cell_centers()
    d = np.hypot(xy[..., 0] - 1.0, xy[..., 1] - 10.0)
    ring = (d > 6.0) & (d < 7.0)
    los, nlos = ring & rm.los[0], ring & ~rm.los[0]
    assert los.sum() > 10 and nlos.sum() > 10  # the rack shadows part of the ring
    assert rm.rsrp_dbm[0][los].min() > rm.rsrp_dbm[0][nlos].max()
    # straight east of the gNB, beyond the rack (x = 7.25 m), the ray is blocked
    assert not rm.los[0, 20, 14] and rm.los[0, 20, 8]


def test_shadowing_std_in_built_maps_matches_sigma():
    # Half of the hall is behind a tall wall (NLOS): check both sigmas over 50 seeds.
    layout = make_layout(20.0, 20.0, 1.0, obstacles=(Box(9.0, 0.0, 10.0, 20.0, height=10.0),))
    cells = [BaseStation("g", 2.0, 10.0, 3.0)]
    base = RadioMap.build(layout, cells, RadioConfig(model="InF-DL", shadowing=False), seed=0)
    res = np.stack([base.rsrp_dbm[0].astype(float) - RadioMap.build(
        layout, cells, RadioConfig(model="InF-DL"), seed=s).rsrp_dbm[0] for s in range(50)])
    los = base.los[0]
    assert los[:, :9].all() and not los[:, 10:].any()
    assert res[:, los].std() == pytest.approx(4.3, rel=0.10)
    assert res[:, ~los].std() == pytest.approx(7.2, rel=0.10)


def test_distance_clamped_to_one_metre_under_the_antenna():
    layout = make_layout(10.0, 10.0, 1.0)
    bs = BaseStation("g", 4.5, 4.5, 0.5)  # exactly at a cell centre, UE height
    rm = RadioMap.build(layout, [bs], RadioConfig(model="InF-SL", shadowing=False), seed=0)
    expected = bs.tx_power_per_re_dbm - (31.84 + 19.0 * lg(3.5))
    assert rm.rsrp_dbm[0, 4, 4] == pytest.approx(expected, abs=1e-4)


def test_hall_beyond_model_range_raises():
    layout = make_layout(160.0, 4.0, 2.0)
    with pytest.raises(PathLossRangeError, match="distance"):
        RadioMap.build(layout, [BaseStation("g", 1.0, 2.0, 3.0)], RadioConfig(model="InH"), 0)


def test_bad_inputs_raise(rack_layout, two_cells, config):
    with pytest.raises(ValueError):
        RadioMap.build(rack_layout, [], config, seed=0)
    with pytest.raises(ValueError, match="duplicate"):
        RadioMap.build(rack_layout, [two_cells[0], two_cells[0]], config, seed=0)
    with pytest.raises(ValueError):
        RadioMap.build(rack_layout, two_cells, config, seed=-1)
    with pytest.raises(ValueError):
        RadioMap.build(rack_layout, two_cells, replace(config, hysteresis_db=1.0,
                                                       a3_offset_db=-2.0), seed=0)


# ------------------------------------------------------------------ handover region
def margin_from(rm: RadioMap) -> np.ndarray:
    r = np.sort(rm.rsrp_dbm.astype(np.float64), axis=0)
    return r[-1] - r[-2]


@pytest.mark.parametrize("hys,off", [(0.0, 0.0), (3.0, 0.0), (2.0, 1.5), (4.0, -2.0)])
def test_handover_region_is_exactly_the_documented_band(rack_layout, two_cells, hys, off):
    cfg = RadioConfig(hysteresis_db=hys, a3_offset_db=off, measurement_noise_db=1.0)
    rm = RadioMap.build(rack_layout, two_cells, cfg, seed=2)
    m = margin_from(rm)
    np.testing.assert_array_equal(rm.handover_region, m <= hys + off)
    expected_p = norm.cdf((hys + off - m) / (math.sqrt(2.0) * 1.0))
    np.testing.assert_allclose(rm.handover_probability, expected_p, atol=1e-6)
    assert rm.metadata["hysteresis_db"] == hys and rm.metadata["a3_offset_db"] == off


def test_handover_region_grows_with_hysteresis(rack_layout, two_cells):
    areas = [RadioMap.build(rack_layout, two_cells, RadioConfig(hysteresis_db=h), seed=2)
             .handover_region.mean() for h in (0.5, 1.0, 3.0, 6.0)]
    assert all(a < b for a, b in zip(areas, areas[1:])), areas
    assert areas[0] > 0


def test_probability_without_measurement_noise_is_the_region(rack_layout, two_cells):
    rm = RadioMap.build(rack_layout, two_cells, RadioConfig(measurement_noise_db=0.0), seed=2)
    np.testing.assert_array_equal(rm.handover_probability, rm.handover_region.astype(np.float32))


# ------------------------------------------------------------------ SINR and throughput
def test_sinr_and_throughput_two_cells(built, two_cells):
    r = built.rsrp_dbm.astype(np.float64)
    lin = 10 ** (r / 10)
    s = lin.max(axis=0)
    n = 10 ** (noise_per_re_dbm(two_cells[0], 9.0) / 10)
    sinr = 10 * np.log10(s / (lin.sum(axis=0) - s + n))
    np.testing.assert_allclose(built.sinr_db, sinr, atol=1e-4)
    se = np.where(sinr < -10, 0.0, np.minimum(0.6 * np.log2(1 + 10 ** (sinr / 10)), SE_NR))
    np.testing.assert_allclose(built.throughput_mbps, se * OCCUPIED_MHZ, rtol=1e-5, atol=1e-3)
    assert built.throughput_mbps.max() <= SE_NR * OCCUPIED_MHZ + 1e-3
    # on the equal-RSRP border the SINR is about 0 dB (interference limited)
    border = margin_from(built) < 0.05
    assert border.any() and np.abs(built.sinr_db[border]).max() < 0.3


def test_single_cell_map(rack_layout, two_cells, config):
    rm = RadioMap.build(rack_layout, two_cells[:1], config, seed=1)
    assert not rm.handover_region.any() and (rm.handover_probability == 0).all()
    assert (rm.serving_cell == 0).all()
    noise = noise_per_re_dbm(two_cells[0], config.noise_figure_db)
    assert noise == pytest.approx(-120.23, abs=0.01)
    np.testing.assert_allclose(rm.sinr_db, rm.rsrp_dbm[0].astype(np.float64) - noise, atol=1e-4)
    # noise-limited only: rate = min(0.6 log2(1 + SINR), 7.41) x 98.28 MHz, capped near the gNB
    sinr = 10 ** (rm.sinr_db.astype(np.float64) / 10)
    np.testing.assert_allclose(rm.throughput_mbps,
                               np.minimum(0.6 * np.log2(1 + sinr), SE_NR) * OCCUPIED_MHZ, rtol=1e-5)
    capped = rm.throughput_mbps == np.float32(SE_NR * OCCUPIED_MHZ)
    assert rm.sinr_db.min() > 10 and capped.any() and not capped.all()


def test_nr_subcarrier_spacing_and_occupied_bandwidth():
    """Issue #15 item 22: the noise per RE used bandwidth / (12 N_PRB) (30.5 kHz, 126 kHz)
    and the throughput the channel bandwidth."""
    fr1 = BaseStation("a", 1.0, 1.0, 3.0)  # 100 MHz, 273 PRB
    fr2 = BaseStation("b", 1.0, 1.0, 3.0, carrier_ghz=28.0, bandwidth_mhz=100.0, n_prb=66)
    assert fr1.subcarrier_spacing_hz == 30e3 and fr2.subcarrier_spacing_hz == 120e3
    assert fr1.occupied_bandwidth_mhz == pytest.approx(98.28)
    assert fr2.occupied_bandwidth_mhz == pytest.approx(95.04)
    assert BaseStation("c", 1.0, 1.0, 3.0, bandwidth_mhz=20.0, n_prb=106
                       ).subcarrier_spacing_hz == 15e3
    with pytest.raises(ValueError, match="exceed"):
        BaseStation("d", 1.0, 1.0, 3.0, bandwidth_mhz=5.0, n_prb=273).subcarrier_spacing_hz


def test_spectral_efficiency_cap_is_a_parameter(rack_layout, two_cells):
    lte = RadioMap.build(rack_layout, two_cells[:1], RadioConfig(max_spectral_efficiency=4.4),
                         seed=1)
    nr = RadioMap.build(rack_layout, two_cells[:1], RadioConfig(), seed=1)
    assert lte.throughput_mbps.max() == np.float32(4.4 * OCCUPIED_MHZ)
    assert nr.throughput_mbps.max() > lte.throughput_mbps.max()
    assert nr.metadata["max_spectral_efficiency"] == SE_NR


def test_truncation_below_minus_10_db():
    # a far, low-power cell gives SINR < -10 dB in part of a long hall
    layout = make_layout(100.0, 4.0, 2.0)
    bs = BaseStation("g", 1.0, 2.0, 3.0, tx_power_dbm=-40.0)
    rm = RadioMap.build(layout, [bs], RadioConfig(model="InF-DL", shadowing=False), seed=0)
    low = rm.sinr_db < -10
    assert low.any() and (rm.throughput_mbps[low] == 0).all()
    assert (rm.throughput_mbps[~low] > 0).all()


# ------------------------------------------------------------------ lookups
def test_rsrp_at_cell_centres_midpoints_and_clamping(built):
    iy, ix = 7, 11
    centre = np.array([[built.x[ix], built.y[iy]]])
    np.testing.assert_allclose(built.rsrp_at(centre)[0], built.rsrp_dbm[:, iy, ix], atol=1e-4)
    mid = np.array([[0.5 * (built.x[ix] + built.x[ix + 1]), 0.5 * (built.y[iy] + built.y[iy + 1])]])
    expected = built.rsrp_dbm[:, iy:iy + 2, ix:ix + 2].astype(np.float64).mean(axis=(1, 2))
    np.testing.assert_allclose(built.rsrp_at(mid)[0], expected, atol=1e-4)
    # a quarter of the way along x only
    q = np.array([built.x[ix] + 0.125, built.y[iy]])
    e = 0.75 * built.rsrp_dbm[:, iy, ix] + 0.25 * built.rsrp_dbm[:, iy, ix + 1]
    np.testing.assert_allclose(built.rsrp_at(q)[0], e, atol=1e-4)
    # outside the hall: clamped to the corner / edge values
    np.testing.assert_allclose(built.rsrp_at(np.array([-5.0, -5.0]))[0],
                               built.rsrp_dbm[:, 0, 0], atol=1e-4)
    np.testing.assert_allclose(built.rsrp_at(np.array([[100.0, built.y[iy]]]))[0],
                               built.rsrp_dbm[:, iy, -1], atol=1e-4)


def test_vectorised_lookup_equals_scalar_path(built):
    xy = np.random.default_rng(0).uniform([-1, -1], [31, 21], size=(200, 2))
    many = built.rsrp_at(xy)
    assert many.shape == (200, 2)
    one = np.concatenate([built.rsrp_at(p) for p in xy])
    np.testing.assert_allclose(many, one, atol=1e-9)
    np.testing.assert_array_equal(built.serving_cell_at(xy), np.argmax(many, axis=1))
    for name in SAMPLED_MAPS:
        v = built.sample(name, xy)
        assert v.shape == (200,)
        np.testing.assert_allclose(v, [built.sample(name, p)[0] for p in xy], atol=1e-9)


def test_sample_matches_the_maps_at_centres(built):
    iy, ix = np.array([0, 5, 39]), np.array([0, 30, 59])
    xy = np.column_stack([built.x[ix], built.y[iy]])
    for name in SAMPLED_MAPS:
        grid = getattr(built, name)
        np.testing.assert_allclose(built.sample(name, xy), grid[iy, ix], atol=1e-4)
    with pytest.raises(KeyError):
        built.sample("rsrp_dbm", xy)


def test_lookup_cost_is_small(built):
    xy1, xy1000 = np.array([[10.2, 5.3]]), np.random.default_rng(1).uniform(0, 20, (1000, 2))
    costs = {}
    for n, xy in ((1, xy1), (1000, xy1000)):
        built.rsrp_at(xy)
        t = time.perf_counter()
        for _ in range(200):
            built.rsrp_at(xy)
        costs[n] = (time.perf_counter() - t) / 200 * 1e6
    print(f"rsrp_at: {costs[1]:.1f} us (N=1), {costs[1000]:.1f} us (N=1000)")
    assert costs[1] < 500 and costs[1000] < 5000  # generous: shared CI cores


def test_summary(built):
    s = built.summary()
    serving = built.rsrp_dbm.max(axis=0).astype(np.float64)
    assert s["shape"] == (40, 60) and s["n_cells"] == 2 and s["cells"] == ("west", "east")
    assert s["rsrp_p5_dbm"] < s["rsrp_p50_dbm"] < s["rsrp_p95_dbm"]
    assert s["rsrp_p50_dbm"] == pytest.approx(float(np.median(serving)))
    assert s["handover_area_share"] == pytest.approx(built.handover_region.mean())
    assert s["share_below_minus100_dbm"] == pytest.approx((serving < -100).mean())
    assert s["mean_throughput_mbps"] == pytest.approx(float(built.throughput_mbps.mean()),
                                                      rel=1e-6)
