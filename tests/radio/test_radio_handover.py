"""A3 handover tracker: time-to-trigger, timer reset, hysteresis against ping-pong."""

from __future__ import annotations

import numpy as np
import pytest

from camp_mujoco.radio import A3HandoverTracker, BaseStation, RadioConfig, RadioMap
from camp_mujoco.radio.handover import NOT_HELD

from radio_helpers import make_layout

GOOD_B = [-80.0, -76.0]  # B - Hys(3) = -79 > -80 + 0: entering condition holds
EQUAL = [-80.0, -78.0]   # B better by 2 dB < Hys: condition does not hold


def tracker(ttt=0.256, hys=3.0, off=0.0, n=2) -> A3HandoverTracker:
    t = A3HandoverTracker(hysteresis_db=hys, offset_db=off, time_to_trigger_s=ttt, n_cells=n)
    t.reset(np.array([-70.0, -90.0] + [-100.0] * (n - 2)))
    assert t.serving == 0
    return t


def test_no_handover_before_ttt_then_handover():
    t = tracker()
    assert not t.update(GOOD_B, 0.1)  # first seen to hold: the timer starts at 0
    assert t.timers_s[1] == 0.0 and t.timers_s[0] == NOT_HELD
    assert not t.update(GOOD_B, 0.1) and not t.update(GOOD_B, 0.1)  # held 0.2 s < 0.256 s
    assert t.serving == 0 and t.timers_s[1] == pytest.approx(0.2)
    assert t.update(GOOD_B, 0.1)  # held 0.3 s >= TTT
    assert t.serving == 1 and t.n_handovers == 1 and (t.timers_s == NOT_HELD).all()
    assert not t.update(GOOD_B, 0.1)  # now served by the better cell: nothing more


def test_exactly_ttt_triggers():
    t = tracker(ttt=0.3)
    assert [t.update(GOOD_B, 0.1) for _ in range(4)] == [False, False, False, True]


def test_ttt_40ms_is_not_ttt_zero():
    """Issue #15 item 19: with 40 ms samples the timer was credited 40 ms on the first sample
    where the condition held, so TTT = 40 ms fired at once, like TTT = 0."""
    t = tracker(ttt=0.04)
    assert not t.update(GOOD_B, 0.04)  # one sample: held for 0 s
    assert not t.update(EQUAL, 0.04)  # broken before 40 ms passed: no handover
    assert not t.update(GOOD_B, 0.04)
    assert t.update(GOOD_B, 0.04) and t.serving == 1  # held at two samples 40 ms apart
    assert tracker(ttt=0.0).update(GOOD_B, 0.04)


def test_timer_resets_when_condition_breaks():
    t = tracker()
    t.update(GOOD_B, 0.1)
    t.update(GOOD_B, 0.1)
    assert not t.update(EQUAL, 0.1)  # breaks: timer stopped
    assert t.timers_s[1] == NOT_HELD
    assert not any(t.update(GOOD_B, 0.1) for _ in range(3))
    assert t.serving == 0
    assert t.update(GOOD_B, 0.1) and t.serving == 1


def literal_a3(rsrp, times, hys, off, ttt, serving):
    """TS 38.331 A3 read literally, by times rather than timers: hand over at the first
    sample k where some neighbour's entering condition held at every sample j..k with
    t_k - t_j >= TTT, counting only samples after the previous handover."""
    out, since = [], 0
    for k in range(len(rsrp)):
        ready = []
        for n in range(rsrp.shape[1]):
            if n == serving:
                continue
            j = k
            while j >= since and rsrp[j, n] - hys > rsrp[j, serving] + off:
                if times[k] - times[j] >= ttt - 1e-9:
                    ready.append(n)
                    break
                j -= 1
        if ready:
            serving = max(ready, key=lambda n: (rsrp[k, n], -n))
            since = k + 1
        out.append(serving)
    return out


@pytest.mark.parametrize("ttt", [0.0, 0.04, 0.08, 0.256])
def test_tracker_equals_the_literal_rule(ttt):
    rng = np.random.default_rng(int(ttt * 1000))
    for _ in range(30):
        n = int(rng.integers(2, 4))
        rsrp = -85.0 + rng.normal(0.0, 0.8, size=(200, n)).cumsum(axis=0)
        dt = rng.choice([0.04, 0.04, 0.02, 0.1], size=200)
        times = np.cumsum(dt)
        t = A3HandoverTracker(3.0, 0.5, ttt, n)
        t.reset(rsrp[0])
        want = literal_a3(rsrp[1:], times[1:], 3.0, 0.5, ttt, t.serving)
        got = []
        for row, d in zip(rsrp[1:], dt[1:]):
            t.update(row, float(d))
            got.append(t.serving)
        assert got == want


def test_ttt_zero_is_immediate_and_offset_counts():
    t = tracker(ttt=0.0)
    assert t.update(GOOD_B, 0.01)
    t = tracker(ttt=0.0, off=2.0)  # needs B - 3 > A + 2
    assert not t.update(GOOD_B, 0.01) and t.update([-80.0, -74.9], 0.01)


def test_hysteresis_prevents_ping_pong():
    rng = np.random.default_rng(0)
    # two cells that fluctuate around each other by up to +-2.5 dB
    samples = [np.array([-80.0, -80.0 + d]) for d in rng.uniform(-2.5, 2.5, 500)]
    with_hys = tracker(ttt=0.0, hys=3.0)
    without = tracker(ttt=0.0, hys=0.0)
    n_with = sum(with_hys.update(s, 0.01) for s in samples)
    n_without = sum(without.update(s, 0.01) for s in samples)
    assert n_with == 0 and n_without > 50


def test_strongest_ready_neighbour_wins():
    t = tracker(ttt=0.0, n=3)
    assert t.update([-80.0, -70.0, -65.0], 0.1) and t.serving == 2


def test_reset_and_input_checks():
    t = A3HandoverTracker(3.0, 0.0, 0.256, 2)
    with pytest.raises(RuntimeError):
        t.update([-80.0, -70.0], 0.1)
    assert t.reset([-80.0, -70.0]) == 1
    assert t.reset([-80.0, -70.0], serving=0) == 0
    with pytest.raises(ValueError):
        t.reset([-80.0, -70.0], serving=2)
    with pytest.raises(ValueError):
        t.update([-80.0], 0.1)
    with pytest.raises(ValueError):
        t.update([-80.0, np.nan], 0.1)
    with pytest.raises(ValueError):
        A3HandoverTracker(-1.0, 0.0, 0.1, 2)


def test_handover_along_a_path_happens_past_the_region():
    layout = make_layout(40.0, 4.0, 0.5)
    bss = [BaseStation("w", 1.0, 2.0, 3.0), BaseStation("e", 39.0, 2.0, 3.0)]
    cfg = RadioConfig(hysteresis_db=3.0, shadowing=False)
    rm = RadioMap.build(layout, bss, cfg, seed=0)
    t = A3HandoverTracker(cfg.hysteresis_db, cfg.a3_offset_db, 0.0, 2)
    path = np.column_stack([np.linspace(2.0, 38.0, 721), np.full(721, 2.0)])
    t.reset(rm.rsrp_at(path[0])[0])
    where = [p for p in path if t.update(rm.rsrp_at(p)[0], 0.05)]
    assert len(where) == 1  # exactly one handover, west -> east
    x = where[0][0]
    assert x > 20.0  # beyond the equal-RSRP border at x = 20 ...
    assert rm.sample("handover_probability", where[0])[0] < 0.5  # ... outside the band
    inside = path[(rm.sample("handover_probability", path) > 0.5) & (path[:, 0] > 20.0)]
    assert inside[:, 0].max() < x <= inside[:, 0].max() + 0.2


def test_update_path_equals_repeated_update():
    from camp_mujoco.radio.handover import A3HandoverTracker

    rng = np.random.default_rng(5)
    # a crossing from cell 0 to cell 1 with noise, at 20 ms ticks, plus a stretch of no event
    t = np.linspace(0.0, 1.0, 120)
    rsrp = np.stack([-80 - 20 * t, -100 + 20 * t], axis=1) + rng.normal(0, 1.5, (120, 2))
    dt = np.full(120, 0.02)
    one = A3HandoverTracker(3.0, 0.0, 0.1, 2)
    many = A3HandoverTracker(3.0, 0.0, 0.1, 2)
    one.reset(rsrp[0])
    many.reset(rsrp[0])
    serving_one = []
    for k in range(120):
        one.update(rsrp[k], 0.02)
        serving_one.append(one.serving)
    count, serving_many = many.update_path(rsrp, dt)
    assert count == one.n_handovers >= 1
    np.testing.assert_array_equal(serving_many, serving_one)
    np.testing.assert_array_equal(many.timers_s, one.timers_s)
    # no entering condition anywhere: fast path, timers cleared
    quiet = np.full((10, 2), -90.0)
    quiet[:, many.serving] = -70.0  # the serving cell stays far stronger
    count, serving = many.update_path(quiet, np.full(10, 0.02))
    assert count == 0 and (serving == many.serving).all()
    assert (many.timers_s == NOT_HELD).all()
