"""Small layouts shared by the radio tests (kept tiny so the suite stays fast)."""

from __future__ import annotations

from camp_mujoco.world.layout import Box, Goal, Layout, Rect


def make_layout(width: float = 30.0, depth: float = 20.0, resolution: float = 0.5,
                obstacles: tuple[Box, ...] = ()) -> Layout:
    """A hall with the given racks, a start corner and a goal in the far corner."""
    return Layout(width, depth, resolution, obstacles=obstacles,
                  start_region=Rect(0.5, 0.5, 2.0, 2.0), goal=Goal(width - 1.0, depth - 1.0, 0.5),
                  robot_radius=0.3)


#: A tall rack 4..5 m east of the west gNB (at x = 1, y = 10), spanning y = 6..14.
RACK = Box(5.0, 6.0, 6.0, 14.0, height=4.0, name="rack")
