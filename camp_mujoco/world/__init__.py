"""Warehouse geometry: layout, occupancy grid, collision and line-of-sight queries."""

from camp_mujoco.world.layout import Box, Goal, Layout, Rect

__all__ = ["Box", "Goal", "Layout", "Rect"]
