"""Geodesic cells over the explored ground (`GeodesicCells`) and the ``voda_geo`` quantizer:
cells that do not cross a wall, the Euclidean fallbacks, relabelling, checkpoints, the
factory and the shipped config."""

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import AgentConfigError, HybridQAgent, ValueAwareODAQuantizer, make_quantizer
from camp_mujoco.agents.quantizers import GeodesicVODAQuantizer, quantizer_parameters
from camp_mujoco.agents.quantizers.geodesic import GeodesicCells
from camp_mujoco.agents.quantizers.ground import ExploredGround

BOX = ([0.0, 0.0], [10.0, 10.0])


def _walled_ground() -> ExploredGround:
    """A 10 m x 10 m box, 1 m bins, every bin explored except the wall x in [4, 6) for
    y < 8: the two sides meet only along the top two rows."""
    ground = ExploredGround(np.array(BOX[0]), np.array(BOX[1]), 1.0)
    xs, ys = np.meshgrid(np.arange(10) + 0.5, np.arange(10) + 0.5)
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    ground.add(pts[~((pts[:, 0] > 4) & (pts[:, 0] < 6) & (pts[:, 1] < 8))])
    return ground


def test_a_cell_does_not_cross_a_wall_that_the_euclidean_one_crosses():
    cells = GeodesicCells(_walled_ground())
    mu = np.array([[3.5, 1.5],    # west of the wall, near it
                   [9.5, 5.5]])   # east, far from the wall's east face
    cells.relabel(mu)
    east_of_wall = np.array([[6.5, 1.5]])
    assert ((east_of_wall - mu) ** 2).sum(axis=1).argmin() == 0  # Euclidean: across the wall
    assert cells.labels_of(east_of_wall)[0] == 1                  # geodesic: its own side
    assert cells.labels_of(np.array([[0.5, 0.5]]))[0] == 0
    assert cells.n_relabels == 1


def test_unreached_ground_keeps_the_euclidean_nearest_and_unvisited_bins_have_no_label():
    ground = ExploredGround(np.array(BOX[0]), np.array(BOX[1]), 1.0)
    ground.add(np.array([[0.5, 0.5], [1.5, 0.5], [8.5, 8.5]]))  # two islands of ground
    cells = GeodesicCells(ground)
    mu = np.array([[0.5, 0.5], [1.7, 0.5]])  # both start on the west island
    cells.relabel(mu)
    assert cells.labels_of(np.array([[8.5, 8.5]]))[0] == 1  # unreached: Euclidean
    wall = np.array([[5.5, 5.5], [0.2, 9.9]])  # never visited
    np.testing.assert_array_equal(cells.labels_of(wall), [-1, -1])


def test_codevectors_starting_in_one_bin_share_its_ground_by_euclidean_distance():
    ground = ExploredGround(np.array(BOX[0]), np.array(BOX[1]), 1.0)
    ground.add(np.array([[x + 0.5, 0.5] for x in range(10)]))  # a corridor along y = 0.5
    cells = GeodesicCells(ground)
    mu = np.array([[4.1, 0.5], [4.7, 0.5]])  # both nearest to the bin centred at 4.5
    cells.relabel(mu)
    row = cells.labels_of(np.array([[x + 0.5, 0.5] for x in range(10)]))
    np.testing.assert_array_equal(row, [0, 0, 0, 0, 1, 1, 1, 1, 1, 1])


def _annealed_geo(**params) -> GeodesicVODAQuantizer:
    params = {"K_max": 2, **params}
    q = GeodesicVODAQuantizer(2, T_max=1.0, T_min=0.5, split_test=False, pace=False,
                              init_codevector=[3.5, 1.5], **params)
    q.bind(2, *BOX)
    q.update(np.array([3.5, 1.5]))
    return q


def test_voda_geo_is_voda_until_annealing_ends_and_geodesic_after():
    q = _annealed_geo()
    q.mu = np.array([[3.5, 1.5], [9.5, 5.5]])
    for x in _walled_ground().points():
        q.observe_td(x, 0, 0, 0.0)
    east = np.array([6.5, 1.5])
    q.done = False
    assert q.assign(east) == 0 and q._cells.n_relabels == 0  # annealing: Euclidean
    q.done = True
    assert q.assign(east) == 1 and q.assign(east[None, :])[0] == 1
    assert q._cells.n_relabels == 1


def test_states_in_unvisited_bins_get_vodas_euclidean_cell():
    q = _annealed_geo()
    q.mu = np.array([[3.5, 1.5], [9.5, 5.5]])
    for x in _walled_ground().points():
        q.observe_td(x, 0, 0, 0.0)
    q.done = True
    in_wall = np.array([[4.5, 1.5], [5.5, 3.5], [5.9, 7.9], [4.1, 0.2]])  # never visited
    assigned = q.assign(in_wall)  # labels the ground
    assert (q._cells.labels_of(in_wall) == -1).all()
    euclidean = ((in_wall[:, None] - q.mu) ** 2).sum(2).argmin(1)
    assert set(euclidean.tolist()) == {0, 1}
    np.testing.assert_array_equal(assigned, euclidean)
    assert [q.assign(x) for x in in_wall] == euclidean.tolist()
    assert q._cells.labels_of(np.array([[6.5, 1.5]]))[0] == 1  # a visited bin: geodesic


def test_labels_follow_a_changed_codebook_at_once_and_new_ground_every_n_transitions():
    q = _annealed_geo(geodesic_every=3)
    q.mu = np.array([[1.5, 1.5], [8.5, 1.5]])
    q.done = True
    q.observe_td(np.array([1.5, 1.5]), 0, 0, 0.0)
    q.assign(np.array([1.5, 1.5]))
    assert q._cells.n_relabels == 1
    q.observe_td(np.array([2.5, 1.5]), 0, 0, 0.0)  # new ground, 1 of 3 transitions
    q.assign(np.array([1.5, 1.5]))
    assert q._cells.n_relabels == 1
    q.observe_td(np.array([2.5, 1.5]), 0, 0, 0.0)
    q.observe_td(np.array([2.5, 1.5]), 0, 0, 0.0)
    q.assign(np.array([1.5, 1.5]))
    assert q._cells.n_relabels == 2
    q.observe_td(np.array([2.5, 1.5]), 0, 0, 0.0)  # no new ground: no relabel however long
    for _ in range(5):
        q.observe_td(np.array([1.5, 1.5]), 0, 0, 0.0)
    q.assign(np.array([1.5, 1.5]))
    assert q._cells.n_relabels == 2
    q.mu = q.mu + 0.1  # the codebook moved
    q.assign(np.array([1.5, 1.5]))
    assert q._cells.n_relabels == 3


def test_batched_ground_and_assignment_equal_one_state_at_a_time():
    one, many = _annealed_geo(), _annealed_geo()
    X = np.random.default_rng(0).uniform(0.0, 10.0, (200, 2))
    for x in X:
        one.observe_td(x, 0, 0, 0.0)
    many.observe_td_batch(X, np.zeros(200, np.intp), np.zeros(200, np.intp), np.zeros(200))
    for q in (one, many):
        q.mu = np.array([[2.0, 2.0], [8.0, 8.0]])
        q.done = True
    np.testing.assert_array_equal(one._cells.ground.count, many._cells.ground.count)
    np.testing.assert_array_equal(one.assign(X), many.assign(X))
    np.testing.assert_array_equal(one.assign(X), [one.assign(x) for x in X])


def test_a_checkpoint_keeps_the_labels_and_a_mismatched_one_is_refused():
    q = _annealed_geo()
    q.mu = np.array([[3.5, 1.5], [9.5, 5.5]])
    for x in _walled_ground().points():
        q.observe_td(x, 0, 0, 0.0)
    q.done = True
    X = np.random.default_rng(1).uniform(0.0, 10.0, (100, 2))
    before = q.assign(X)
    copy = _annealed_geo()
    copy.set_state(q.get_state())
    np.testing.assert_array_equal(copy.assign(X), before)
    assert copy._cells.n_relabels == 0  # the stored labels, not recomputed ones
    assert copy.get_params()["geodesic_bin"] == 1.0
    bad = q.get_state()
    bad["geo_labels"] = bad["geo_labels"][:-1]
    with pytest.raises(AgentConfigError, match="geo_labels"):
        _annealed_geo().set_state(bad)
    with pytest.raises(AgentConfigError, match="geo_n"):
        _coarse_set_state(q.get_state())


def _coarse_set_state(state):
    coarse = GeodesicVODAQuantizer(2, K_max=2, T_max=1.0, T_min=0.5, geodesic_bin=2.0,
                                   init_codevector=[3.5, 1.5])
    coarse.bind(2, *BOX)
    coarse.update(np.array([3.5, 1.5]))
    coarse.set_state(state)


@pytest.mark.parametrize("params, field", [(dict(geodesic_bin=0.0), "geodesic_bin"),
                                           (dict(geodesic_every=0), "geodesic_every")])
def test_bad_geodesic_settings_name_the_field(params, field):
    with pytest.raises(AgentConfigError, match=field):
        make_quantizer("voda_geo", dim=2, **params)


def test_voda_geo_needs_a_bounded_box():
    with pytest.raises(AgentConfigError, match="voda_geo"):
        GeodesicVODAQuantizer(2).bind(2, None, None)


def test_the_factory_takes_every_voda_parameter_and_refuses_unknown_ones():
    voda = set(quantizer_parameters(ValueAwareODAQuantizer))
    assert set(quantizer_parameters(GeodesicVODAQuantizer)) == voda | {"geodesic_bin", "geodesic_every"}
    assert make_quantizer("voda_geo", dim=2, K_max=121, anneal_K_max=16).K_max == 121
    with pytest.raises(AgentConfigError, match="Kmax"):
        make_quantizer("voda_geo", dim=2, Kmax=121)


def test_the_shipped_voda_geo_config_is_voda_K121_with_geodesic_cells(tmp_path):
    """`voda_geo.toml` is candidate 35 of benchmarks/results/grid_vs_oda_2000ep/tuning.md:
    voda at K_max = 121 and 2000 episodes, the quantizer's name and the two geodesic
    settings aside."""
    from camp_mujoco.experiments.config import load_config

    shipped = load_config("voda_geo")
    voda = load_config("voda", ["quantizer.params.K_max=121", "training.episodes=2000"])
    params = dict(shipped.quantizer.params)
    assert shipped.quantizer.name == "voda_geo" and voda.quantizer.name == "voda"
    assert (params.pop("geodesic_bin"), params.pop("geodesic_every")) == (1.0, 100)
    assert params == voda.quantizer.params
    assert shipped.agent == voda.agent and shipped.env == voda.env and shipped.training == voda.training
    agent = shipped.make_agent(spaces.Box(0.0, 40.0, shape=(2,)), spaces.Discrete(8))
    assert isinstance(agent.quantizer, GeodesicVODAQuantizer)
    path = agent.save(tmp_path / "agent.npz")
    assert isinstance(HybridQAgent.load(path).quantizer, GeodesicVODAQuantizer)


def test_novelty_growth_stays_euclidean_whatever_cell_the_agent_used():
    """A state 3 m from a codevector across a wall and 5 m from its geodesic cell's one is
    not novel at radius 3.5 m (voda would not grow there either)."""
    q = _annealed_geo(K_max=5, novelty_radius=3.5)
    q.mu = np.array([[3.5, 1.5], [9.5, 5.5]])
    q.rho = np.full(2, 0.5)
    for x in _walled_ground().points():
        q.observe_td(x, 0, 0, 0.0)
    q._novel = None  # the ground's far corners were novel; not this test's states
    q.done = True
    east = np.array([6.5, 1.5])
    k = q.assign(east)
    assert k == 1
    q.observe_td(east, k, 0, 0.0)
    assert q.update(east) == [] and q.K == 2
    q.observe_td(np.array([9.5, 0.5]), 1, 0, 0.0)  # 5 m from both: novel
    assert q.K == 2 and len(q.update(np.array([9.5, 0.5]))) == 1 and q.K == 3
