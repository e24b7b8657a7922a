"""The calibrated track multiplier makes commanded and achieved yaw rate agree."""

import re

import numpy as np
import pytest

from camp_mujoco.resources import models_dir
from camp_mujoco.sim.calibrate import heading_step_response, open_loop_yaw_ratio
from camp_mujoco.robot.params import RobotParams

SPINS = ((0.0, 1.0), (0.3, -1.2))


def test_ideal_track_turns_far_too_slowly():
    r = open_loop_yaw_ratio(RobotParams(track_multiplier=1.0), SPINS, hold_s=3.0)
    assert np.all(r < 0.55) and np.all(r > 0.3)


def test_calibrated_multiplier_matches_commanded_yaw_rate():
    r = open_loop_yaw_ratio(RobotParams(), SPINS, hold_s=3.0)
    assert np.all(np.abs(r - 1.0) < 0.06), r


def test_calibration_recorded_in_readme():
    text = (models_dir() / "husky" / "README.md").read_text()
    m = re.search(r"\*\*after \(calibrated\)\*\* \| \*\*([0-9.]+)\*\*", text)
    assert m and float(m.group(1)) == RobotParams().track_multiplier


def test_step_response_mujoco():
    s = heading_step_response(RobotParams(), "mujoco", decisions=2)
    assert s.settling_time_s < 1.6 and s.overshoot_deg < 3.0
    assert abs(s.final_error_deg) < 1.0


@pytest.mark.slow
def test_full_calibration_reproduces_recorded_multiplier():
    from camp_mujoco.sim.calibrate import calibrate_track_multiplier

    m, hist = calibrate_track_multiplier(RobotParams())
    assert m == pytest.approx(RobotParams().track_multiplier, rel=0.03)
    assert abs(hist[-1]["mean_ratio"] - 1.0) < 0.01
