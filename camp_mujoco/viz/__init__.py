"""Pictures of scenarios and radio fields (OpenCV only)."""

from camp_mujoco.viz.heatmap import RSRP_RANGE_DBM, colorize, radio_floor_image
from camp_mujoco.viz.map_view import MapCanvas, render_scenario_png

__all__ = ["RSRP_RANGE_DBM", "MapCanvas", "colorize", "radio_floor_image", "render_scenario_png"]
