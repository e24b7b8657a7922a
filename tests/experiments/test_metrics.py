import math

import numpy as np
import pytest

from camp_mujoco.experiments.metrics import (episode_metrics, fraction_of_oracle, full_return,
                                             iqm, iqm_ci, iqm_difference_ci,
                                             paired_mean_difference_ci)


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


def test_fraction_of_oracle_by_hand():
    # IQM / IQM: the middle halves of 1..8 (4.5) and of 2..16 (9.0)
    assert fraction_of_oracle(iqm(np.arange(1, 9)), iqm(np.arange(2, 17, 2))) == pytest.approx(0.5)
    assert fraction_of_oracle(-30.0, 120.0) == pytest.approx(-0.25)
    for oracle in (0.0, -5.0, float("nan"), float("inf")):
        assert math.isnan(fraction_of_oracle(10.0, oracle))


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


def test_paired_mean_difference_ci_resamples_pairs_together():
    base = np.array([100.0, -120.0, 110.0, 105.0, -115.0, 108.0, 112.0, 109.0])  # lost starts spread wide
    ahead = base + np.array([1.0, 2.0, 1.5, 0.5, 1.0, 2.0, 1.0, 1.0])
    diff, low, high = paired_mean_difference_ci(ahead, base, seed=1)
    assert diff == pytest.approx(1.25)
    assert 0.0 < low <= diff <= high <= 2.0  # paired: the spread of the runs cancels
    _, ulow, _ = iqm_difference_ci(ahead, base, seed=1)
    assert ulow < 0.0  # unpaired, the same lead is lost in the spread
    assert paired_mean_difference_ci([3.0, 4.0], [1.0, 2.0]) == (2.0, 2.0, 2.0)
    with pytest.raises(ValueError, match="equal lengths"):
        paired_mean_difference_ci([1.0, 2.0], [1.0])


# ------------------------------------------------------------------ link metrics
def test_weighted_percentile_by_hand():
    from camp_mujoco.experiments.metrics import weighted_percentile

    # 20 equal weights: the 5th percentile is the smallest value (1 of 20 = 5 %)
    assert weighted_percentile(np.arange(20.0)[::-1], np.ones(20), 5.0) == 0.0
    # weight 0.04 below 1.0, then 0.96 at 7.0: 5 % is reached only by the second value
    assert weighted_percentile([1.0, 7.0], [0.04, 0.96], 5.0) == 7.0
    assert weighted_percentile([1.0, 7.0], [0.05, 0.95], 5.0) == 1.0
    # padding of weight 0 never counts, whatever its value
    assert weighted_percentile([-1e9, 3.0, 4.0], [0.0, 1.0, 1.0], 0.0) == 3.0
    assert weighted_percentile([2.0, 3.0], [1.0, 1.0], 100.0) == 3.0
    assert math.isnan(weighted_percentile([2.0], [0.0], 5.0))
    with pytest.raises(ValueError):
        weighted_percentile([1.0, 2.0], [1.0], 5.0)
    with pytest.raises(ValueError):
        weighted_percentile([1.0], [-1.0], 5.0)
    with pytest.raises(ValueError):
        weighted_percentile([1.0], [1.0], 101.0)


def test_link_metrics_by_hand():
    from camp_mujoco.experiments.metrics import link_metrics

    rate = [100.0, 0.0, 50.0, 50.0]
    dt = [1.0, 0.5, 0.5, 0.0]  # the last is padding
    m = link_metrics(rate, dt, handovers=3, handover_interruption_s=0.02)
    assert m["mean_throughput_mbps"] == pytest.approx((100.0 + 0.0 + 25.0) / 2.0)
    assert m["p5_throughput_mbps"] == 0.0  # 0.5 s of 2 s (25 %) at zero
    assert m["outage_time_s"] == pytest.approx(0.5)
    assert m["handover_interruption_s"] == pytest.approx(0.06)
    unknown = link_metrics(None, dt, handovers=1)
    assert math.isnan(unknown["mean_throughput_mbps"]) and math.isnan(unknown["outage_time_s"])
    assert unknown["handover_interruption_s"] == pytest.approx(0.040)  # the stated default
    with pytest.raises(ValueError):
        link_metrics(rate, dt, handovers=1, handover_interruption_s=-0.01)
    with pytest.raises(ValueError):
        link_metrics(rate, dt[:2], handovers=1)


def test_episode_metrics_link_fields():
    infos = [
        _info(0.95, -0.05, 0.0, 0, 1.0, 3.0, [-90.0, -95.0], [1.0, 2.0]),
        _info(100.0, -0.02, -10.0, 2, 2.0, 4.0, [-80.0, -80.0], [1.0, 0.0], success=True),
    ]
    plain = episode_metrics(infos)
    assert math.isnan(plain.mean_throughput_mbps) and math.isnan(plain.p5_throughput_mbps)
    assert plain.handover_interruption_s == pytest.approx(2 * 0.040)
    for info, rate in zip(infos, ([200.0, 20.0], [300.0, 300.0])):
        info["path_throughput_mbps"] = np.array(rate)
    m = episode_metrics(infos, handover_interruption_s=0.05)
    assert m.mean_throughput_mbps == pytest.approx((200.0 + 40.0 + 300.0) / 4.0)
    assert m.p5_throughput_mbps == 20.0  # 2 s of 4 s at 20 Mbit/s
    assert m.outage_time_s == 0.0
    assert m.handover_interruption_s == pytest.approx(0.1)
    # the other fields do not depend on the link samples
    assert m.mean_rsrp_dbm == plain.mean_rsrp_dbm and m.full_return == plain.full_return
    assert set(m.as_dict()) >= {"mean_throughput_mbps", "p5_throughput_mbps", "outage_time_s",
                                "handover_interruption_s"}
