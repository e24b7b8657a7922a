"""The k-d tree of boxes over the explored ground (``kdtree``): boxes that partition the
state box, splits where the ground is and nowhere else, Q rows copied so a split does not
change the greedy policy, checkpoints, and bad settings."""

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import AgentConfigError, HybridQAgent, KDTreeQuantizer, make_quantizer
from camp_mujoco.agents.quantizers import Grow, Split

BOX = spaces.Box(0.0, 8.0, shape=(2,), dtype=np.float64)  # 8 m x 8 m


def _tree(**params):
    q = KDTreeQuantizer(2, **{"K_max": 16, "split_every": 1, **params})  # every check due
    q.bind(4, BOX.low, BOX.high)
    return q


def _see(q, points):
    for x in points:
        q.observe_td(np.asarray(x, dtype=float), 0, 0, 0.0)


def _ground(x0, x1, y0, y1, step=0.5):
    """States on a 0.5 m lattice covering [x0, x1) x [y0, y1) (one per ground bin)."""
    xs, ys = np.arange(x0, x1, step) + 0.25, np.arange(y0, y1, step) + 0.25
    return np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)


def test_the_tree_starts_as_the_state_box_and_every_state_falls_in_a_box():
    q = _tree()
    assert q.K == 1 and q.initial_K == 1
    np.testing.assert_array_equal(q.codevectors, [[4.0, 4.0]])
    assert list(q.assign(np.array([[0.0, 0.0], [8.0, 8.0], [-3.0, 20.0]]))) == [0, 0, 0]


def _check(q):
    """One more transition (on ground already seen) and the split check."""
    q.observe_td(np.array([1.25, 1.25]), 0, 0, 0.0)
    return q.update(np.array([1.25, 1.25]))


def test_a_box_with_more_ground_than_its_share_is_halved_across_its_longest_side():
    q = _tree(split_area=10.0)  # ("auto" would be 64 m^2 / 16 = 4 m^2)
    _see(q, _ground(0, 4, 0, 4))  # 16 m^2 explored in the south-west quarter
    assert _check(q) == [Split(0, 1)] and q.K == 2
    np.testing.assert_array_equal(q.lo, [[0.0, 0.0], [4.0, 0.0]])  # a tie: cut across x
    np.testing.assert_array_equal(q.hi, [[4.0, 8.0], [8.0, 8.0]])
    assert list(q.assign(np.array([[3.9, 7.0], [4.0, 7.0], [8.0, 0.0]]))) == [0, 1, 1]
    assert _check(q) == [Split(0, 2)]  # box 0 (4 x 8 m) holds all 16 m^2: cut across y
    np.testing.assert_array_equal(q.lo[2], [0.0, 4.0])
    assert _check(q) == [Split(0, 3)]  # box 0 is 4 x 4 m with 16 m^2 > 10
    np.testing.assert_allclose(q.ground_per_box(), [8.0, 0.0, 0.0, 8.0])
    assert _check(q) == []  # 8 m^2 <= 10 everywhere; the empty boxes never split


def test_splits_wait_for_split_every_transitions_and_stop_at_K_max_and_min_side():
    q = _tree(split_area=0.1, split_every=1000, K_max=3)
    _see(q, _ground(0, 8, 0, 8))
    assert q.update(np.array([1.0, 1.0])) == []  # 256 transitions < 1000
    q.split_every = 1
    assert len(_check(q)) == 1 and q.K == 2  # one box, one cut per check
    assert len(_check(q)) == 1 and q.K == 3
    assert _check(q) == [] and q.K == 3  # K_max
    small = _tree(split_area=0.1, min_side=3.0)
    _see(small, _ground(0, 8, 0, 8))
    for _ in range(10):
        _check(small)
    assert small.K == 4 and ((small.hi - small.lo).max(axis=1) >= 3.0).all()  # 4 x 4 m boxes


def test_a_split_copies_the_q_row_so_the_greedy_policy_does_not_change():
    q = _tree(split_area=10.0)
    agent = HybridQAgent(BOX, spaces.Discrete(3), q, vq_every=1)
    _see(q, _ground(0, 4, 0, 4))
    agent._apply(_check(q))
    agent.q_table[:] = [[1.0, 5.0, 2.0], [4.0, 0.0, 1.0]]
    probe = _ground(0, 8, 0, 8, step=1.0)
    before = [agent.greedy_action(p) for p in probe]
    events = _check(q)
    assert events == [Split(0, 2)]
    agent._apply(events)
    np.testing.assert_array_equal(agent.q_table[2], [1.0, 5.0, 2.0])
    assert [agent.greedy_action(p) for p in probe] == before


def test_a_kdtree_agent_checkpoint_resumes_exactly(tmp_path):
    def make():
        q = KDTreeQuantizer(2, K_max=16, split_area=4.0, split_every=20)
        return HybridQAgent(BOX, spaces.Discrete(4), q, vq_every=2, seed=3)

    def feed(agent, n, seed):
        rng = np.random.default_rng(seed)
        for _ in range(n):
            x = rng.uniform(0.0, 8.0, size=2)
            a = agent.act(x)
            agent.observe(x, a, float(rng.normal()), np.clip(x + rng.normal(size=2), 0.0, 8.0), False)

    agent = make()
    feed(agent, 150, 0)
    resumed = HybridQAgent.load(agent.save(tmp_path / "kd.npz"))
    feed(agent, 150, 1)
    feed(resumed, 150, 1)
    assert agent.quantizer.K > 1
    np.testing.assert_array_equal(resumed.q_table, agent.q_table)
    np.testing.assert_array_equal(resumed.quantizer.lo, agent.quantizer.lo)
    np.testing.assert_array_equal(resumed.quantizer.hi, agent.quantizer.hi)
    np.testing.assert_array_equal(resumed.quantizer._ground.count, agent.quantizer._ground.count)


@pytest.mark.parametrize("params, field", [
    (dict(K_max=0), "K_max"), (dict(split_area=-1.0), "split_area"), (dict(split_every=0), "split_every"),
    (dict(ground_bin=0.0), "ground_bin"), (dict(min_side=float("nan")), "min_side"),
])
def test_bad_kdtree_settings_name_the_field(params, field):
    with pytest.raises(AgentConfigError, match=field):
        make_quantizer("kdtree", dim=2, **params)


def test_the_kdtree_needs_a_bounded_state_box_and_refuses_a_mismatched_checkpoint():
    with pytest.raises(AgentConfigError, match="kdtree"):
        KDTreeQuantizer(2).bind(4, None, None)
    q = _tree()
    state = q.get_state()
    state["hi"] = state["lo"] - 1.0
    with pytest.raises(AgentConfigError, match="lo / hi"):
        _tree().set_state(state)


def test_fresh_share_gives_the_half_without_ground_a_fresh_row():
    q = _tree(split_area=10.0, fresh_share=0.25)
    agent = HybridQAgent(BOX, spaces.Discrete(3), q, vq_every=1, q_init=0.0)
    agent.q_table[0] = [-50.0, -40.0, -60.0]  # learnt where the robot has been
    _see(q, _ground(4, 8, 0, 4))  # all the ground in the upper-x half
    events = _check(q)
    assert events == [Grow(0, 1)]  # the new box is the lower-x half, with no ground
    np.testing.assert_array_equal(q.lo, [[4.0, 0.0], [0.0, 0.0]])
    np.testing.assert_array_equal(q.hi, [[8.0, 8.0], [4.0, 8.0]])
    agent._apply(events)
    np.testing.assert_array_equal(agent.q_table, [[-50.0, -40.0, -60.0], [0.0, 0.0, 0.0]])
    even = _tree(split_area=10.0, fresh_share=0.25)
    _see(even, _ground(2, 6, 0, 4))  # half the ground on each side of x = 4: a copy
    assert _check(even) == [Split(0, 1)]
    with pytest.raises(AgentConfigError, match="fresh_share"):
        make_quantizer("kdtree", dim=2, fresh_share=1.0)


def test_max_area_cuts_a_big_box_the_robot_entered_however_little_ground_it_has():
    q = _tree(split_area=50.0, max_area=20.0)
    _see(q, [[1.0, 1.0]])  # 0.25 m^2 of ground in a 64 m^2 box
    _check(q)
    _check(q)
    assert q.K == 3  # 64 -> 32 (cut) -> the 32 m^2 box with the ground -> 16 m^2: stop
    np.testing.assert_allclose((q.hi - q.lo).prod(axis=1), [16.0, 32.0, 16.0])
    assert _check(q) == []  # the empty 32 m^2 half is never cut
    with pytest.raises(AgentConfigError, match="max_area"):
        make_quantizer("kdtree", dim=2, max_area=0.0)
