import math

import numpy as np
import pytest

from camp_mujoco.experiments.metrics import (episode_metrics, full_return, iqm, iqm_ci,
                                             iqm_difference_ci)


def _info(delay, signal, handover, n_ho, dist, t, rsrp, dt, success=False, collided=False):
    return {"reward_delay": delay, "reward_signal": signal, "reward_handover": handover,
            "handovers": n_ho, "distance_m": dist, "time_s": t, "is_success": success,
            "collided": collided, "path_serving_rsrp_dbm": np.array(rsrp),
            "path_dt_s": np.array(dt)}


def test_hand_made_trajectory_metrics():
    infos = [
        _info(0.95, -0.05, 0.0, 0, 1.0, 3.0, [-90.0, -95.0, -101.0], [1.0, 1.0, 1.0]),
        _info(0.90, -0.08, -10.0, 1, 2.0, 6.0, [-105.0, -99.0], [2.0, 1.0]),
        _info(100.0, -0.02, 0.0, 0, 2.5, 7.5, [-80.0], [1.5], success=True),
    ]
    m = episode_metrics(infos, shortest_length_m=2.0)
    assert m.success and not m.collision and m.decisions == 3
    assert m.time_s == 7.5 and m.path_length_m == 2.5
    assert m.relative_path_length == pytest.approx(1.25)
    # time-weighted mean: (-90 - 95 - 101 - 210 - 99 - 120) / 7.5
    assert m.mean_rsrp_dbm == pytest.approx(-715.0 / 7.5)
    assert m.min_rsrp_dbm == -105.0
    assert m.time_below_poor_s == pytest.approx(1.0 + 2.0)  # -101 for 1 s, -105 for 2 s
    assert m.handovers == 1
    assert m.full_return == pytest.approx(0.95 - 0.05 + 0.9 - 0.08 - 10 + 100 - 0.02)
    assert full_return(infos) == m.full_return


def test_failed_episode_has_no_relative_length():
    m = episode_metrics([_info(-100.0, -0.1, 0, 0, 0.4, 1.0, [-90.0], [1.0], collided=True)],
                        shortest_length_m=5.0)
    assert m.collision and not m.success and math.isnan(m.relative_path_length)


def test_empty_episode_raises():
    with pytest.raises(ValueError):
        episode_metrics([])


def test_iqm_by_hand():
    # middle 50 % of 1..8 is 3, 4, 5, 6
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)
    point, low, high = iqm_ci(np.arange(1, 9), seed=1)
    assert point == pytest.approx(4.5) and low <= point <= high
    assert iqm_ci([3.0, 3.0, 3.0]) == (3.0, 3.0, 3.0)
    assert iqm_ci(np.arange(1, 9), seed=1) == iqm_ci(np.arange(1, 9), seed=1)


def test_iqm_difference_ci_by_hand():
    a, b = np.arange(1.0, 9.0) + 10.0, np.arange(1.0, 9.0)
    diff, low, high = iqm_difference_ci(a, b, seed=3)
    assert diff == pytest.approx(10.0)  # IQMs 14.5 and 4.5
    assert 0.0 < low <= diff <= high  # samples that far apart: the interval excludes 0
    d0, l0, h0 = iqm_difference_ci(b, b, seed=3)
    assert d0 == 0.0 and l0 < 0.0 < h0  # the same sample: 0 inside the interval
    assert iqm_difference_ci([2.0, 2.0], [1.0, 1.0]) == (1.0, 1.0, 1.0)
    assert iqm_difference_ci([5.0], b) == (5.0 - 4.5, 0.5, 0.5)
    assert iqm_difference_ci(a, b, seed=3) == iqm_difference_ci(a, b, seed=3)
