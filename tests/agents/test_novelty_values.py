"""HybridQAgent(novelty_bonus=b): a learnt table of discounted count bonuses for exploring."""

import numpy as np
import pytest

from box_agents import box_agent, random_walk
from camp_mujoco.agents import AgentConfigError, CheckpointError, HybridQAgent
from camp_mujoco.agents.checkpoint import load_npz, save_npz


def test_untried_pairs_start_at_the_largest_bonus_sum_and_updates_follow_the_rule():
    agent = box_agent(novelty_bonus=0.5, gamma=0.9, alpha=0.5)
    np.testing.assert_allclose(agent.novelty_table, 5.0)          # 0.5 / (1 - 0.9)
    x, x2 = np.array([0.5, 0.5]), np.array([1.5, 0.5])
    k, k2 = agent.quantizer.assign(np.array([x, x2]))
    agent.novelty_table[k2] = [1.0, 3.0, 2.0]
    agent.visit_counts[k, 1] = 3.0                                  # bonus 0.5 / sqrt(4)
    agent.observe(x, 1, -1.0, x2, False)
    assert agent.novelty_table[k, 1] == pytest.approx(5.0 + 0.5 * (0.25 + 0.9 * 3.0 - 5.0))
    agent.observe(x2, 0, -100.0, x2, True)                          # terminal: the bonus only
    assert agent.novelty_table[k2, 0] == pytest.approx(1.0 + 0.5 * (0.5 - 1.0))
    # the rewards never enter U, and U never enters Q
    assert agent.q_table[k, 1] == pytest.approx(0.5 * (-1.0 + 0.9 * 0.0))
    assert agent.q_table[k2, 0] == pytest.approx(-50.0)


def test_exploring_choices_read_q_plus_u_and_the_greedy_policy_q_alone():
    agent = box_agent(novelty_bonus=1.0, epsilon=0.0)
    x = np.array([0.5, 0.5])
    k = agent.quantizer.assign(x)
    agent.q_table[k] = [2.0, 1.0, 0.0]
    agent.novelty_table[k] = [0.0, 0.0, 5.0]
    assert agent.act(x) == 2                  # argmax Q + U
    assert agent.act(x, explore=False) == 0   # argmax Q
    assert agent.greedy_action(x) == 0
    mask = np.array([1, 1, 0])
    assert agent.act(x, mask=mask) == 0       # masked actions stay masked
    off = box_agent(epsilon=0.0)
    off.q_table[k] = [2.0, 1.0, 0.0]
    assert off.act(x) == 0 and not off.novelty_table.any()


def test_a_zero_bonus_is_the_plain_agent_bit_for_bit():
    plain = random_walk(box_agent("voda", vq_every=1))
    zero = random_walk(box_agent("voda", vq_every=1, novelty_bonus=0.0))
    np.testing.assert_array_equal(zero.q_table, plain.q_table)
    np.testing.assert_array_equal(zero.quantizer.codevectors, plain.quantizer.codevectors)
    assert zero.quantizer.K > 2                           # rows were grown, and U kept up
    assert zero.novelty_table.shape == zero.q_table.shape and not zero.novelty_table.any()


def test_novelty_values_fall_where_the_walk_has_been_and_follow_codebook_growth():
    agent = random_walk(box_agent("voda", vq_every=1, novelty_bonus=0.2, novelty_gamma=0.8), steps=1500)
    init = 0.2 / (1 - 0.8)
    tried = agent.visit_counts > 0
    assert agent.novelty_table.shape == agent.q_table.shape == (agent.quantizer.K, 3)
    assert agent.quantizer.K > 2                          # novelty growth added rows
    # a first try that lands next to untried pairs keeps U at init (b + gamma init = init);
    # U only falls once what lies beyond has been tried too
    assert np.all(agent.novelty_table[tried] <= init + 1e-9)
    busy = agent.visit_counts >= 50
    assert busy.any() and agent.novelty_table[busy].mean() < 0.8 * init
    np.testing.assert_allclose(agent.novelty_table[~tried], init)  # untried ones did not
    assert np.all(agent.novelty_table > 0)                # bonuses are positive


def test_config_checks():
    for kw in ({"hold_action": True}, {"n_step": 3}, {"soft_temperature": 0.5},
               {"explore_bonus": 1.0}, {"replay_capacity": 10, "replay_batch": 2}):
        with pytest.raises(AgentConfigError, match="novelty_bonus"):
            box_agent(novelty_bonus=1.0, **kw)
    with pytest.raises(AgentConfigError, match="novelty discount < 1"):
        box_agent(novelty_bonus=1.0, gamma=1.0)
    with pytest.raises(AgentConfigError, match="novelty discount < 1"):
        box_agent(novelty_bonus=1.0, gamma=0.9, novelty_gamma=1.0)
    assert box_agent(novelty_bonus=1.0, gamma=1.0, novelty_gamma=0.5).novelty_table[0, 0] == 2.0
    with pytest.raises(AgentConfigError, match="novelty_bonus"):
        box_agent(novelty_bonus=-1.0)
    with pytest.raises(AgentConfigError, match="novelty_bonus > 0"):
        box_agent(novelty_bonus=1.0).check_batchable()


def test_round_trip_and_a_checkpoint_without_its_table(tmp_path):
    agent = random_walk(box_agent("voda", vq_every=1, novelty_bonus=0.2), steps=300)
    path = agent.save(tmp_path / "agent.npz")
    back = HybridQAgent.load(path)
    assert back.novelty_bonus == 0.2
    np.testing.assert_array_equal(back.novelty_table, agent.novelty_table)
    random_walk(agent, steps=200, seed=5)
    random_walk(back, steps=200, seed=5)
    np.testing.assert_array_equal(back.novelty_table, agent.novelty_table)
    np.testing.assert_array_equal(back.q_table, agent.q_table)
    arrays = load_npz(path)
    del arrays["novelty_table"]
    save_npz(tmp_path / "broken.npz", arrays)
    with pytest.raises(CheckpointError, match="novelty_table"):
        HybridQAgent.load(tmp_path / "broken.npz")
