"""HybridQAgent(soft_temperature=T): soft state aggregation over the codevectors."""

import numpy as np
import pytest

from box_agents import box_agent, random_walk
from camp_mujoco.agents import AgentConfigError, HybridQAgent


@pytest.mark.parametrize("quantizer", ["grid", "voda"])
def test_a_tiny_temperature_is_the_hard_agent_bit_for_bit(quantizer):
    kw = {"vq_every": 1} if quantizer == "voda" else {}
    hard = random_walk(box_agent(quantizer, **kw))
    soft = random_walk(box_agent(quantizer, soft_temperature=1e-9, **kw))
    np.testing.assert_array_equal(soft.q_table, hard.q_table)
    np.testing.assert_array_equal(soft.visit_counts, hard.visit_counts)
    np.testing.assert_array_equal(soft.quantizer.codevectors, hard.quantizer.codevectors)


def test_every_row_moves_toward_the_target_by_its_weight():
    agent = box_agent(soft_temperature=0.5, alpha=0.5)
    agent.q_table[:] = 2.0
    x = np.array([1.0, 0.5])          # on the border of cells (0, 0) and (1, 0)
    w = agent._soft_weights(x)
    assert w.sum() == pytest.approx(1.0) and w.argmax() in (0, 1)
    before = agent.q_table.copy()
    agent.observe(x, 1, 6.0, x, True)  # terminal: the target is the reward
    expect = before[:, 1] + 0.5 * w * (6.0 - before[:, 1])
    np.testing.assert_allclose(agent.q_table[:, 1], expect, rtol=1e-12)
    np.testing.assert_array_equal(agent.q_table[:, [0, 2]], before[:, [0, 2]])
    assert np.all(agent.q_table[:, 1] <= 6.0) and np.all(agent.q_table[:, 1] >= 2.0)
    assert agent.visit_counts.sum() == 1 and agent.visit_counts[agent.quantizer.assign(x), 1] == 1


def test_the_greedy_policy_and_the_bootstrap_read_the_blend():
    agent = box_agent(soft_temperature=0.5, gamma=0.5, alpha=1.0)
    agent.q_table[:] = 0.0
    left, right = agent.quantizer.assign(np.array([[0.5, 0.5], [1.5, 0.5]]))
    agent.q_table[left] = [5.0, 0.0, 2.0]    # the cell centred at (0.5, 0.5)
    agent.q_table[right] = [-5.0, 0.0, 2.0]  # its neighbour along x
    x = np.array([1.0, 0.5])              # between their centres (0.5, 0.5) and (1.5, 0.5)
    blend = agent._soft_weights(x) @ agent.q_table
    assert agent.greedy_action(x) == int(np.argmax(blend)) == 2  # no single row's argmax
    assert agent.greedy_action(np.array([0.5, 0.5])) == 0
    np.testing.assert_array_equal(agent.greedy_actions(np.array([x, [0.5, 0.5]])), [2, 0])
    s = np.array([3.5, 3.5])
    before, w = agent.q_table[:, 0].copy(), agent._soft_weights(s)
    td = agent.observe(s, 0, 1.0, x, False)
    target = 1.0 + 0.5 * blend.max()      # bootstraps on the blend at x, not on one row
    assert td == pytest.approx(target - w @ before, rel=1e-12)
    np.testing.assert_allclose(agent.q_table[:, 0], before + w * (target - before), rtol=1e-12)


def test_soft_temperature_is_checked_and_round_trips(tmp_path):
    with pytest.raises(AgentConfigError, match="soft_temperature"):
        box_agent(soft_temperature=-1.0)
    for bad in ({"hold_action": True}, {"n_step": 3}, {"explore_bonus": 1.0},
                {"replay_capacity": 10, "replay_batch": 2}):
        with pytest.raises(AgentConfigError, match="soft_temperature"):
            box_agent(soft_temperature=0.5, **bad)
    with pytest.raises(AgentConfigError, match="soft_temperature"):
        box_agent(soft_temperature=0.5).check_batchable()
    agent = random_walk(box_agent(soft_temperature=0.5), steps=100)
    loaded = HybridQAgent.load(agent.save(tmp_path / "a.npz"))
    assert loaded.soft_temperature == 0.5
    probes = np.random.default_rng(1).uniform(0, 4, (20, 2))
    assert [loaded.greedy_action(p) for p in probes] == [agent.greedy_action(p) for p in probes]
