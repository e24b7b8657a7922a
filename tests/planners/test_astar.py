import math

import numpy as np
import pytest

from camp_mujoco.planners.astar import NoPathError, astar_cells, shortest_path
from camp_mujoco.world import Box, Goal, Layout, Rect


def test_grid_astar_straight_and_diagonal_costs():
    free = np.ones((10, 10), bool)
    path = astar_cells(free, (0, 0), (0, 9))
    assert len(path) == 10 and all(iy == 0 for iy, _ in path)
    diag = astar_cells(free, (0, 0), (9, 9))
    assert len(diag) == 10 and diag == [(k, k) for k in range(10)]


def test_grid_astar_goes_around_a_wall_optimally():
    free = np.ones((7, 7), bool)
    free[1:7, 3] = False  # wall with a gap at the top row (iy = 0)
    path = astar_cells(free, (6, 0), (6, 6))
    cost = sum(math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in zip(path, path[1:]))
    # the optimum, from an exhaustive Dijkstra over the same moves
    assert cost == pytest.approx(_dijkstra(free, (6, 0), (6, 6)))
    assert all(free[c] for c in path)


def _dijkstra(free, start, goal):
    import heapq
    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, (y, x) = heapq.heappop(heap)
        if (y, x) == goal:
            return d
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if not (dy or dx):
                    continue
                ny_, nx_ = y + dy, x + dx
                if not (0 <= ny_ < free.shape[0] and 0 <= nx_ < free.shape[1]) or not free[ny_, nx_]:
                    continue
                if dy and dx and not (free[y + dy, x] and free[y, x + dx]):
                    continue
                nd = d + math.hypot(dy, dx)
                if nd < dist.get((ny_, nx_), math.inf):
                    dist[(ny_, nx_)] = nd
                    heapq.heappush(heap, (nd, (ny_, nx_)))
    return math.inf


def test_astar_matches_exhaustive_dijkstra_on_random_maps():
    rng = np.random.default_rng(0)
    for _ in range(20):
        free = rng.random((15, 15)) > 0.3
        free[0, 0] = free[14, 14] = True
        try:
            path = astar_cells(free, (0, 0), (14, 14))
        except NoPathError:
            assert _dijkstra(free, (0, 0), (14, 14)) == math.inf
            continue
        cost = sum(math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in zip(path, path[1:]))
        assert cost == pytest.approx(_dijkstra(free, (0, 0), (14, 14)))


def test_blocked_goal_raises():
    free = np.ones((5, 5), bool)
    free[2, 2] = False
    with pytest.raises(NoPathError, match="goal"):
        astar_cells(free, (0, 0), (2, 2))


def _hall(obstacles=()):
    return Layout(width=20.0, depth=10.0, resolution=0.1, obstacles=tuple(obstacles),
                  start_region=Rect(1, 1, 2, 2), goal=Goal(18.0, 5.0, 0.5), robot_radius=0.5)


def test_open_hall_shortest_path_is_the_straight_line():
    path = shortest_path(_hall(), (2.0, 5.0))
    assert path.length_m == pytest.approx(16.0, abs=1e-9)
    assert len(path.waypoints) == 2


def test_path_around_a_rack_has_the_known_length():
    # a rack from y = 0 to 7 at x = 9..10: the disc (r = 0.5) passes its top corner at
    # (9.5 +- 0.5, 7 + 0.5); the any-angle optimum wraps the inflated corner.
    rack = Box(9.0, 0.0, 10.0, 7.0, height=2.0, name="rack")
    layout = _hall([rack])
    path = shortest_path(layout, (2.0, 5.0))
    # lower bound: straight lines via the inflated corners (9, 7.5) and (10, 7.5)
    lower = math.hypot(7.0, 2.5) + 1.0 + math.hypot(8.0, 2.5)
    assert lower - 1e-9 <= path.length_m <= lower * 1.03
    assert path.length_m < path.grid_length_m
    for a, b in zip(path.waypoints, path.waypoints[1:]):
        assert not layout.segment_in_collision(a, b)


def test_distance_field_equals_astar_costs():
    from camp_mujoco.planners.astar import distance_field

    rng = np.random.default_rng(3)
    free = rng.random((12, 12)) > 0.25
    free[0, 0] = free[11, 11] = True
    field = distance_field(free, (11, 11), resolution=0.5)
    for start in [(0, 0), (5, 3), (2, 9)]:
        if not free[start]:
            continue
        try:
            path = astar_cells(free, start, (11, 11))
        except NoPathError:
            assert np.isinf(field[start])
            continue
        cost = sum(math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in zip(path, path[1:]))
        assert field[start] == pytest.approx(0.5 * cost)


def test_astar_policy_reaches_the_goal_in_the_thesis_hall():
    import gymnasium as gym

    import camp_mujoco  # noqa: F401
    from camp_mujoco.experiments.evaluation import evaluation_starts, run_episode
    from camp_mujoco.planners.astar import AStarPolicy

    env = gym.make("camp_mujoco/CampNav-v0", scenario="thesis")
    policy = AStarPolicy(env)
    for start in evaluation_starts(env.unwrapped.layout, 3, 12345):
        infos, _ = run_episode(env, policy, start)
        assert infos[-1]["is_success"], start
        assert len(infos) < 60
