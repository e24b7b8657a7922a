import numpy as np
import pytest

from camp_mujoco.world import Box, Goal, Layout, Rect


@pytest.fixture
def layout():
    rack = Box(4.0, 2.0, 5.0, 6.0, height=3.0, name="rack")
    return Layout(width=10.0, depth=8.0, resolution=0.1, obstacles=(rack,),
                  start_region=Rect(0.5, 0.5, 2.0, 2.0), goal=Goal(9.0, 7.0, 0.5),
                  robot_radius=0.3)


def test_grid_axes_are_cell_centres(layout):
    assert layout.shape == (80, 100)
    np.testing.assert_allclose(layout.x_centers[:2], [0.05, 0.15])
    np.testing.assert_allclose(layout.y_centers[-1], 7.95)
    np.testing.assert_array_equal(layout.to_cell([[0.05, 0.05], [9.99, 7.99], [4.55, 3.0]]),
                                  [[0, 0], [79, 99], [30, 45]])


def test_clearance_by_hand(layout):
    # inside the rack 0.5 m from its west face; 1 m west of it; 1 m from the south wall
    # and 1.5 m from the west wall; 0.5 m diagonally off the rack corner (5, 6)
    pts = [[4.5, 4.0], [3.0, 4.0], [1.5, 1.0], [5.3, 6.4]]
    np.testing.assert_allclose(layout.clearance(pts), [-0.5, 1.0, 1.0, 0.5])


def test_in_collision_disc_against_rack_and_walls(layout):
    pts = [[3.69, 4.0], [3.71, 4.0], [0.29, 4.0], [0.31, 4.0], [9.8, 7.8]]
    np.testing.assert_array_equal(layout.in_collision(pts), [False, True, True, False, True])


def test_occupancy_inflated_by_radius(layout):
    raw = layout.occupancy(inflate=False)
    inflated = layout.occupancy(inflate=True)
    assert raw.sum() == 10 * 40  # 1 m x 4 m rack at 0.1 m cells
    assert (inflated >= raw).all() and inflated.sum() > raw.sum()
    # a cell centre 0.25 m west of the rack is blocked for a 0.3 m robot, 0.35 m is free
    iy, ix = layout.to_cell([[3.75, 4.0]])[0]
    assert inflated[iy, ix]
    iy, ix = layout.to_cell([[3.65, 4.0]])[0]
    assert not inflated[iy, ix]


def test_segment_collision(layout):
    assert layout.segment_in_collision([2.0, 4.0], [7.0, 4.0])
    assert not layout.segment_in_collision([2.0, 7.0], [7.0, 7.0])


def test_sample_free_is_seeded_and_collision_free(layout):
    a = layout.sample_free(np.random.default_rng(3), 50)
    b = layout.sample_free(np.random.default_rng(3), 50)
    np.testing.assert_array_equal(a, b)
    assert not layout.in_collision(a).any()
    assert layout.start_region.contains(a).all()


def test_sample_free_raises_when_region_is_blocked(layout):
    with pytest.raises(ValueError, match="no collision-free position"):
        layout.sample_free(np.random.default_rng(0), 1, region=Rect(4.2, 3.0, 4.8, 5.0),
                           max_tries=5)


@pytest.mark.parametrize("name", ["thesis", "dense_aisles", "three_cell"])
def test_certainly_free_points_are_free(layout, name):
    """`certainly_free` claims only points the exact test finds free, most of the free
    ones, and none outside the hall."""
    from camp_mujoco.scenario import load_scenario

    for hall in (layout, load_scenario(name).layout):
        rng = np.random.default_rng(5)
        xy = rng.uniform(-1.0, 1.0, (40_000, 2)) + rng.uniform(
            0.0, 1.0, (40_000, 2)) * (hall.width, hall.depth)
        sure = hall.certainly_free(xy)
        free = ~hall.in_collision(xy)
        assert not (sure & ~free).any()
        assert sure.sum() > 0.5 * free.sum()
        outside = (xy < 0).any(axis=1) | (xy[:, 0] > hall.width) | (xy[:, 1] > hall.depth)
        assert not sure[outside].any()


def test_ray_crossings_respect_box_height(layout):
    src = [1.0, 4.0, 2.0]
    targets = [[9.0, 4.0, 1.0],    # through the 3 m rack
               [9.0, 4.0, 6.0],    # over the rack (x = 4..5) the ray is 3.5-4.0 m high: clears the 3 m top
               [1.0, 7.5, 1.0],    # parallel to the rack, never crosses it
               [3.9, 4.0, 1.0]]    # stops short of the rack
    np.testing.assert_array_equal(layout.count_crossings(src, targets), [1, 0, 0, 0])
    np.testing.assert_array_equal(layout.line_of_sight(src, targets), [False, True, True, True])


def test_ray_parallel_to_an_axis_inside_slab():
    two = (Box(2, 0, 3, 10, height=5, name="a"), Box(5, 0, 6, 10, height=5, name="b"))
    layout = Layout(10, 10, 0.5, two, Rect(0, 0, 1, 1), Goal(9, 9, 0.5), 0.3)
    # horizontal ray at constant y and z crosses both racks
    assert layout.count_crossings([0.5, 5.0, 1.0], [[9.5, 5.0, 1.0]])[0] == 2


def test_rasterised_occupancy_equals_the_per_cell_tests():
    """Issue #15 item 3: occupancy is rasterised per box; it must equal clearance / inside
    tests on every cell centre, boxes touching the walls and each other included."""
    rng = np.random.default_rng(3)
    for trial in range(20):
        w, d, res = 20.0, 12.0, float(rng.choice([0.2, 0.25, 0.5]))
        boxes = []
        for i in range(int(rng.integers(0, 15))):
            x0, y0 = rng.uniform(0, w - 0.3), rng.uniform(0, d - 0.3)
            x1, y1 = min(w, x0 + rng.uniform(0.1, 6)), min(d, y0 + rng.uniform(0.1, 4))
            boxes.append(Box(x0, y0, x1, y1, height=2.0, name=f"b{i}"))
        lay = Layout(width=w, depth=d, resolution=res, obstacles=tuple(boxes),
                     start_region=Rect(0, 0, 1, 1), goal=Goal(10.0, 6.0, 1.0),
                     robot_radius=float(rng.uniform(0.1, 1.0)))
        centres = lay.cell_centers().reshape(-1, 2)
        np.testing.assert_array_equal(lay.occupancy(inflate=True),
                                      lay.in_collision(centres).reshape(lay.shape))
        np.testing.assert_array_equal(lay.occupancy(inflate=False),
                                      lay._inside_any(centres, 0.0).reshape(lay.shape))


def test_occupancy_memory_is_bounded_by_the_grid():
    import tracemalloc

    boxes = tuple(Box(1.0 + 0.19 * (i % 100), 1.0 + 0.19 * (i // 100), 1.1 + 0.19 * (i % 100),
                      1.1 + 0.19 * (i // 100), height=1.0, name=f"r{i}") for i in range(1000))
    lay = Layout(width=200.0, depth=200.0, resolution=0.2, obstacles=boxes,
                 start_region=Rect(150, 150, 160, 160), goal=Goal(180.0, 180.0, 1.0),
                 robot_radius=0.3)
    tracemalloc.start()
    occ = lay.occupancy()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert occ.shape == (1000, 1000) and occ.any()
    assert peak < 64 * 2**20  # cells x boxes float64 temporaries would need 7.45 GiB
