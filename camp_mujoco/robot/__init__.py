"""The Husky-like robot: parameters and the Ruckig-smoothed heading tracker."""

from camp_mujoco.robot.params import DEFAULT_PARAMS, RobotConfigError, RobotParams
from camp_mujoco.robot.tracker import HeadingTracker, TickCommand, wrap_angle

__all__ = ["DEFAULT_PARAMS", "HeadingTracker", "RobotConfigError", "RobotParams",
           "TickCommand", "wrap_angle"]
