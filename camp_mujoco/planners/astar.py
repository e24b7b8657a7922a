"""Network-blind shortest paths on the inflated occupancy grid.

`shortest_path` runs A* over the 8-connected grid of free cells (a cell is free when a robot
disc centred there does not collide, `Layout.occupancy(inflate=True)`), with the octile
distance as the admissible heuristic, then shortens the cell path by string pulling: a
waypoint is dropped when the straight segment between its neighbours is collision-free for
the robot disc. The result is a collision-free polyline from the start to the goal and its
length in metres; it is the "shortest collision-free path" that path efficiency is measured
against (the string-pulled length is within a few per cent of the true any-angle optimum,
the raw 8-connected length up to 8 % above it).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from camp_mujoco.world.layout import Layout

__all__ = ["AStarPolicy", "GridPath", "NoPathError", "astar_cells", "shortest_path"]

_SQRT2 = math.sqrt(2.0)
_MOVES = ((1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
          (1, 1, _SQRT2), (1, -1, _SQRT2), (-1, 1, _SQRT2), (-1, -1, _SQRT2))


class NoPathError(ValueError):
    """Start and goal are not connected in the free space."""


@dataclass(frozen=True)
class GridPath:
    """A collision-free path.

    Attributes:
        waypoints: (N, 2) polyline from the start to the goal [m].
        length_m: its length [m].
        grid_length_m: length of the raw 8-connected cell path [m] (before string pulling).
    """

    waypoints: np.ndarray
    length_m: float
    grid_length_m: float


def astar_cells(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]
                ) -> list[tuple[int, int]]:
    """A* over an 8-connected boolean grid ``free`` (ny, nx), cells given as (iy, ix).

    Diagonal moves need both side neighbours free (no corner cutting). Costs are in cells
    (1 or sqrt 2). Returns the cell path from start to goal inclusive.

    Raises:
        NoPathError: if start or goal is blocked or they are not connected.
    """
    ny, nx = free.shape
    for name, cell in (("start", start), ("goal", goal)):
        if not (0 <= cell[0] < ny and 0 <= cell[1] < nx) or not free[cell]:
            raise NoPathError(f"{name} cell {cell} is blocked or outside the grid")
    gy, gx = goal

    def h(iy: int, ix: int) -> float:
        dy, dx = abs(iy - gy), abs(ix - gx)
        return (dx + dy) + (_SQRT2 - 2.0) * min(dx, dy)

    g = np.full(free.shape, np.inf)
    parent = np.full(free.shape + (2,), -1, dtype=np.int64)
    closed = np.zeros(free.shape, dtype=bool)
    g[start] = 0.0
    heap = [(h(*start), 0.0, start)]
    while heap:
        _, cost, (iy, ix) = heapq.heappop(heap)
        if closed[iy, ix]:
            continue
        closed[iy, ix] = True
        if (iy, ix) == goal:
            path = [goal]
            while path[-1] != start:
                py, px = parent[path[-1]]
                path.append((int(py), int(px)))
            return path[::-1]
        for dy, dx, step in _MOVES:
            jy, jx = iy + dy, ix + dx
            if not (0 <= jy < ny and 0 <= jx < nx) or not free[jy, jx] or closed[jy, jx]:
                continue
            if dy and dx and not (free[iy + dy, ix] and free[iy, ix + dx]):
                continue
            new = cost + step
            if new < g[jy, jx]:
                g[jy, jx] = new
                parent[jy, jx] = (iy, ix)
                heapq.heappush(heap, (new + h(jy, jx), new, (jy, jx)))
    raise NoPathError(f"no path from cell {start} to cell {goal}")


def _polyline_length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0


def shortest_path(layout: Layout, start_xy, goal_xy=None) -> GridPath:
    """Shortest collision-free path for the robot disc from ``start_xy`` to ``goal_xy``
    (default: the layout's goal) [m]. The path ends at the goal's centre."""
    goal_xy = layout.goal.xy if goal_xy is None else np.asarray(goal_xy, float)
    start_xy = np.asarray(start_xy, float)
    free = ~layout.occupancy(inflate=True)
    start_cell = tuple(int(v) for v in layout.to_cell(start_xy))
    goal_cell = tuple(int(v) for v in layout.to_cell(goal_xy))
    cells = astar_cells(free, start_cell, goal_cell)
    res = layout.resolution
    centres = (np.array(cells, dtype=float)[:, ::-1] + 0.5) * res
    raw = np.vstack([start_xy, centres[1:-1], goal_xy]) if len(cells) > 1 else \
        np.vstack([start_xy, goal_xy])
    grid_length = _polyline_length(raw)
    # String pulling: from each kept point jump to the farthest point still in view.
    kept = [0]
    i = 0
    while i < len(raw) - 1:
        j = len(raw) - 1
        while j > i + 1 and layout.segment_in_collision(raw[i], raw[j]):
            j -= 1
        kept.append(j)
        i = j
    waypoints = raw[kept]
    return GridPath(waypoints=waypoints, length_m=_polyline_length(waypoints),
                    grid_length_m=grid_length)


def distance_field(free: np.ndarray, goal: tuple[int, int], resolution: float) -> np.ndarray:
    """Geodesic distance [m] from every free cell to ``goal`` over the 8-connected grid
    (Dijkstra from the goal, the same moves and costs as `astar_cells`); inf where the goal
    cannot be reached. ``free``: (ny, nx) bool."""
    ny, nx = free.shape
    dist = np.full(free.shape, np.inf)
    if not free[goal]:
        raise NoPathError(f"goal cell {goal} is blocked")
    dist[goal] = 0.0
    heap = [(0.0, goal)]
    while heap:
        d, (iy, ix) = heapq.heappop(heap)
        if d > dist[iy, ix]:
            continue
        for dy, dx, step in _MOVES:
            jy, jx = iy + dy, ix + dx
            if not (0 <= jy < ny and 0 <= jx < nx) or not free[jy, jx]:
                continue
            if dy and dx and not (free[iy + dy, ix] and free[iy, ix + dx]):
                continue
            nd = d + step * resolution
            if nd < dist[jy, jx]:
                dist[jy, jx] = nd
                heapq.heappush(heap, (nd, (jy, jx)))
    return dist


class AStarPolicy:
    """Network-blind shortest-path following for a CampNav env (the A* baseline).

    The geodesic distance to the goal over the inflated occupancy grid (the field A*
    searches, computed once by Dijkstra from the goal) is the cost-to-go; at each decision
    every heading is simulated from the robot's true pose with the kinematic decision model,
    colliding ones are dropped, and the heading whose end point has the smallest cost-to-go
    is taken. It ignores the radio entirely. Privileged by design: it reads the pose.
    """

    def __init__(self, env):
        from camp_mujoco.sim import make_backend

        self.env = env.unwrapped
        layout = self.layout = self.env.layout
        free = ~layout.occupancy(inflate=True)
        goal_cell = tuple(int(v) for v in layout.to_cell(layout.goal.xy))
        self.cost_to_go = distance_field(free, goal_cell, layout.resolution)
        self._probe = make_backend("kinematic", layout, params=self.env.robot_params)

    def __call__(self, obs) -> int:
        x, y, yaw = self.env.backend.pose
        return self.action_at(x, y, yaw)

    def action_at(self, x: float, y: float, yaw: float) -> int:
        """The action from pose ``(x, y, yaw)`` (what `__call__` does at the env's pose)."""
        goal = self.layout.goal
        best, best_cost = 0, np.inf
        for action in range(8):
            self._probe.set_pose((x, y, yaw))
            result = self._probe.step_decision(action * math.pi / 4, self.env.step_length)
            if result.collided:
                continue
            path = result.positions
            if (np.hypot(path[:, 0] - goal.x, path[:, 1] - goal.y) <= goal.tolerance).any():
                return action
            iy, ix = self.layout.to_cell(result.pose[:2])
            cost = self.cost_to_go[iy, ix]
            if cost < best_cost - 1e-9:
                best, best_cost = action, cost
        return best
