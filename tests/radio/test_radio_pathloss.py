"""Path loss against the TR 38.901 formulas evaluated by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from camp_mujoco.radio import (
    BaseStation,
    PathLossRangeError,
    decorrelation_distance_m,
    path_loss_db,
    path_loss_los_db,
    path_loss_nlos_db,
    shadow_fading_sigma_db,
)

lg = math.log10
POINTS = [(1.0, 3.5), (10.0, 3.5), (30.0, 28.0), (100.0, 0.5), (450.0, 60.0)]


def inf_los(d, f):
    return 31.84 + 21.50 * lg(d) + 19.00 * lg(f)


def inf_sl(d, f):
    return 33 + 25.5 * lg(d) + 20 * lg(f)


HAND_NLOS = {
    "InF-SL": lambda d, f: max(inf_los(d, f), inf_sl(d, f)),
    "InF-DL": lambda d, f: max(inf_los(d, f), inf_sl(d, f), 18.6 + 35.7 * lg(d) + 20 * lg(f)),
    "InF-SH": lambda d, f: max(inf_los(d, f), 32.4 + 23.0 * lg(d) + 20 * lg(f)),
    "InF-DH": lambda d, f: max(inf_los(d, f), 33.63 + 21.9 * lg(d) + 20 * lg(f)),
}


@pytest.mark.parametrize("model", sorted(HAND_NLOS))
@pytest.mark.parametrize("d,f", POINTS)
def test_inf_matches_hand_formulas(model, d, f):
    assert path_loss_db(model, d, f, True) == pytest.approx(inf_los(d, f), abs=1e-9)
    assert path_loss_db(model, d, f, False) == pytest.approx(HAND_NLOS[model](d, f), abs=1e-9)


def test_inf_dl_max_clause_switches_from_sl_to_dl():
    # DL exceeds SL only beyond d = 10**(14.4 / 10.2) ~ 25.8 m.
    assert path_loss_nlos_db("InF-DL", 10.0, 3.5) == pytest.approx(inf_sl(10, 3.5))
    assert path_loss_nlos_db("InF-DL", 100.0, 3.5) == pytest.approx(
        18.6 + 35.7 * 2 + 20 * lg(3.5))


@pytest.mark.parametrize("d,f", [(1.0, 3.5), (2.0, 3.5), (20.0, 3.5), (150.0, 28.0)])
def test_inh_matches_hand_formulas(d, f):
    los = 32.4 + 17.3 * lg(d) + 20 * lg(f)
    nlos = max(los, 17.30 + 38.3 * lg(d) + 24.9 * lg(f))
    assert path_loss_db("InH", d, f, True) == pytest.approx(los, abs=1e-9)
    assert path_loss_db("InH", d, f, False) == pytest.approx(nlos, abs=1e-9)


def test_inh_nlos_max_clause_is_active_at_short_range():
    # At 2 m, 3.5 GHz the NLOS formula is below LOS: the max() returns the LOS value.
    assert 17.30 + 38.3 * lg(2) + 24.9 * lg(3.5) < 32.4 + 17.3 * lg(2) + 20 * lg(3.5)
    assert path_loss_nlos_db("InH", 2.0, 3.5) == path_loss_los_db("InH", 2.0, 3.5)


def test_vectorised_over_distance_and_los():
    d = np.array([[2.0, 20.0, 200.0]])
    los = np.array([[True], [False]])
    pl = path_loss_db("InF-SL", d, 3.5, los)
    assert pl.shape == (2, 3)
    for j, dj in enumerate(d[0]):
        assert pl[0, j] == pytest.approx(inf_los(dj, 3.5))
        assert pl[1, j] == pytest.approx(HAND_NLOS["InF-SL"](dj, 3.5))


@pytest.mark.parametrize("model,d", [("InF-DL", 0.99), ("InF-SH", 600.5), ("InH", 150.1),
                                     ("InH", 0.0), ("InF-SL", float("nan"))])
def test_distance_out_of_range_raises(model, d):
    with pytest.raises(PathLossRangeError) as e:
        path_loss_db(model, np.array([5.0, d]), 3.5, True)
    assert e.value.quantity == "distance"
    assert (e.value.value == d) or (math.isnan(d) and math.isnan(e.value.value))
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("f", [0.49, 100.5])
def test_frequency_out_of_range_raises(f):
    with pytest.raises(PathLossRangeError, match=f"frequency {f:g} GHz"):
        path_loss_db("InF-DH", 10.0, f, False)


def test_distance_limits_themselves_are_valid():
    assert np.isfinite(path_loss_db("InF-DL", np.array([1.0, 600.0]), 100.0, False)).all()
    assert np.isfinite(path_loss_db("InH", np.array([1.0, 150.0]), 0.5, True)).all()


def test_unknown_model_raises():
    with pytest.raises(ValueError, match="unknown path-loss model"):
        path_loss_db("UMa", 10.0, 3.5, True)
    with pytest.raises(ValueError):
        shadow_fading_sigma_db("InF", True)


def test_sigmas_and_decorrelation_distances():
    expected = {"InF-SL": 5.7, "InF-DL": 7.2, "InF-SH": 5.9, "InF-DH": 4.0, "InH": 8.03}
    for model, s in expected.items():
        assert shadow_fading_sigma_db(model, False) == s
        assert shadow_fading_sigma_db(model, True) == (3.0 if model == "InH" else 4.3)
        assert decorrelation_distance_m(model, True) == 10.0
        assert decorrelation_distance_m(model, False) == (6.0 if model == "InH" else 10.0)
    np.testing.assert_array_equal(shadow_fading_sigma_db("InF-DL", np.array([True, False])),
                                  [4.3, 7.2])


@pytest.mark.parametrize("d,los_dbm,dl_dbm", [(10, -75, -80), (30, -85, -93), (50, -90, -101)])
def test_radio_md_sanity_values(d, los_dbm, dl_dbm):
    bs = BaseStation("g", 0, 0, 3.0, tx_power_dbm=24.0, carrier_ghz=3.5, n_prb=273)
    assert bs.tx_power_per_re_dbm == pytest.approx(-11.15, abs=0.01)
    assert bs.tx_power_per_re_dbm - path_loss_db("InF-DL", d, 3.5, True) == pytest.approx(
        los_dbm, abs=1.5)
    assert bs.tx_power_per_re_dbm - path_loss_db("InF-DL", d, 3.5, False) == pytest.approx(
        dl_dbm, abs=1.5)
