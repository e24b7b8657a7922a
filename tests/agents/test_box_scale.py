"""Box-scaled features (``HybridQAgent(box_scale=True)``): a square box changes nothing, bit
for bit; a long box makes voda's cells long; figures read the cells in state units; the
settings' checks and checkpoints."""

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import AgentConfigError, HybridQAgent, make_quantizer

from box_agents import ACTIONS, BOX, random_walk

LONG = spaces.Box(np.zeros(2, np.float32), np.array([16.0, 4.0], np.float32))  # 16 m x 4 m


def _voda(box, **kw) -> HybridQAgent:
    q = make_quantizer("voda", dim=2, K_max=24, anneal_K_max=2, novelty_radius="auto")
    params = dict(alpha=0.5, alpha_decay=0.9, epsilon=0.5, epsilon_decay=0.9, vq_every=4,
                  vq_step_decay=0.5, seed=3)
    return HybridQAgent(box, ACTIONS, q, **{**params, **kw})


def _long_walk(agent, steps=3000, seed=0):
    """A noisy random walk along and across the long box, episodes of 200 steps."""
    rng = np.random.default_rng(seed)
    x = np.array([0.5, 2.0])
    for t in range(steps):
        a = agent.act(x)
        x2 = np.clip(x + np.array([[0.6, 0.0], [-0.6, 0.0], [0.0, 0.6]])[a] * rng.choice([1, -1])
                     + rng.normal(0.0, 0.1, 2), [0.0, 0.0], [16.0, 4.0])
        agent.observe(x, a, -0.1, x2, False)
        x = x2
        if t % 200 == 199:
            agent.end_episode()
    return agent


def test_on_a_square_box_it_is_the_unscaled_agent_bit_for_bit():
    plain, scaled = _voda(BOX), _voda(BOX, box_scale=True)
    random_walk(plain, steps=1500)
    random_walk(scaled, steps=1500)
    assert scaled._scale is None
    np.testing.assert_array_equal(plain.q_table, scaled.q_table)
    np.testing.assert_array_equal(plain.quantizer.codevectors, scaled.quantizer.codevectors)


def test_on_a_long_box_the_quantizer_sees_a_square_of_the_same_area():
    agent = _voda(LONG, box_scale=True)
    np.testing.assert_allclose(agent._scale, [0.5, 2.0])  # 16 x 4 m -> 8 x 8
    plain = _voda(LONG)
    assert agent.quantizer._radius == pytest.approx(plain.quantizer._radius)  # same area
    _long_walk(agent)
    states = np.random.default_rng(1).uniform([0.0, 0.0], [16.0, 4.0], (500, 2))
    np.testing.assert_array_equal(agent.cells_of(states),
                                  agent.quantizer.assign(states * agent._scale))
    np.testing.assert_allclose(agent.state_codevectors,
                               np.asarray(agent.quantizer.codevectors) / agent._scale)
    assert [agent.act(s, explore=False) for s in states[:20]] == \
        [int(agent.q_table[k].argmax()) + agent.action_start for k in agent.cells_of(states[:20])]


def test_cells_are_longer_along_the_long_side_than_without_the_scaling():
    scaled, plain = _long_walk(_voda(LONG, box_scale=True)), _long_walk(_voda(LONG))
    xs, ys = np.meshgrid(np.linspace(0.05, 15.95, 160), np.linspace(0.05, 3.95, 40))
    grid = np.stack([xs.ravel(), ys.ravel()], axis=1)

    def extent_ratio(agent):  # mean x-extent / mean y-extent of the cells over the box
        cells = agent.cells_of(grid)
        spans = [np.ptp(grid[cells == k], axis=0) for k in np.unique(cells)]
        return np.mean([s[0] for s in spans]) / np.mean([s[1] for s in spans])

    assert extent_ratio(scaled) > 1.5 * extent_ratio(plain)


def test_settings_are_checked_and_kept_in_checkpoints(tmp_path):
    with pytest.raises(AgentConfigError, match="box_scale and normalize"):
        _voda(LONG, box_scale=True, normalize=True)
    unbounded = spaces.Box(np.array([0.0, -np.inf]), np.array([4.0, np.inf]), dtype=np.float64)
    with pytest.raises(AgentConfigError, match="finite observation box"):
        _voda(unbounded, box_scale=True)
    agent = _long_walk(_voda(LONG, box_scale=True), steps=600)
    loaded = HybridQAgent.load(agent.save(tmp_path / "a.npz"))
    assert loaded.box_scale and loaded.get_params() == agent.get_params()
    states = np.random.default_rng(2).uniform([0.0, 0.0], [16.0, 4.0], (200, 2))
    np.testing.assert_array_equal(loaded.cells_of(states), agent.cells_of(states))


def test_state_codevectors_undo_the_standardisation_of_normalize():
    q = make_quantizer("voda", dim=2, K_max=24, anneal_K_max=2, novelty_radius=0.8)
    agent = _long_walk(HybridQAgent(LONG, ACTIONS, q, normalize=True, vq_every=4,
                                    alpha_decay=0.9, vq_step_decay=0.5, seed=3), steps=600)
    assert agent.quantizer.K > 1
    mu = np.asarray(agent.quantizer.codevectors, dtype=float)
    np.testing.assert_allclose(agent.normalizer.transform(agent.state_codevectors), mu, atol=1e-9)
