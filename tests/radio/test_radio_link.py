"""`radio.link` (per-serving-cell SINR/rate used by the env) agrees with the derived maps."""

from __future__ import annotations

import numpy as np
import pytest

from camp_mujoco.radio import RadioMap
from camp_mujoco.radio.link import noise_per_re_dbm, serving_link


def test_serving_link_with_best_cell_equals_the_maps(rack_layout, two_cells, config):
    rm = RadioMap.build(rack_layout, two_cells, config, seed=4)
    r = np.moveaxis(rm.rsrp_dbm.astype(np.float64), 0, -1)  # (ny, nx, C)
    noise = noise_per_re_dbm(two_cells, config.noise_figure_db)
    occupied = np.array([b.occupied_bandwidth_mhz for b in two_cells])  # 98.28 MHz each
    sinr, rate = serving_link(r, rm.serving_cell, noise, occupied)
    np.testing.assert_allclose(sinr, rm.sinr_db, atol=1e-4)
    np.testing.assert_allclose(rate, rm.throughput_mbps, rtol=1e-5, atol=1e-3)
    # the weaker cell as server gives a lower SINR everywhere
    worse, _ = serving_link(r, 1 - rm.serving_cell, noise, occupied)
    assert (worse <= sinr + 1e-9).all()


def test_point_version_equals_vectorised():
    from camp_mujoco.radio.link import serving_link, serving_link_at_point

    rng = np.random.default_rng(2)
    noise = np.array([-129.0, -128.0, -131.0])
    bw = np.array([100.0, 50.0, 20.0])
    for _ in range(50):
        rsrp = rng.uniform(-130, -60, 3)
        serving = int(rng.integers(3))
        sinr, rate = serving_link(rsrp, serving, noise, bw)
        p_sinr, p_rate = serving_link_at_point(rsrp, serving, noise, bw)
        assert p_sinr == pytest.approx(float(sinr), abs=1e-9)
        assert p_rate == pytest.approx(float(rate), abs=1e-9)


def test_cap_is_a_parameter_of_the_link():
    rsrp, noise, bw = np.array([-60.0, -140.0]), np.array([-125.0, -125.0]), np.array([98.28] * 2)
    _, nr = serving_link(rsrp, 0, noise, bw)  # SINR 65 dB: capped
    _, lte = serving_link(rsrp, 0, noise, bw, max_spectral_efficiency=4.4)
    assert float(nr) == pytest.approx(8 * 948 / 1024 * 98.28) and float(lte) == pytest.approx(4.4 * 98.28)
