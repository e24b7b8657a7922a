"""HybridQAgent(q_average=H): the greedy policy reads Q averaged over episode ends."""

import numpy as np
import pytest

from box_agents import box_agent, random_walk
from camp_mujoco.agents import AgentConfigError, CheckpointError, HybridQAgent
from camp_mujoco.agents.quantizers import Grow, Merge, Split
from camp_mujoco.agents.checkpoint import load_npz, save_npz
from camp_mujoco.agents.hybrid_q import _ages_after


def test_the_average_is_the_mean_of_episode_end_tables_up_to_h_then_exponential():
    agent = box_agent(q_average=3)
    ends = []
    for value in (1.0, 2.0, 6.0, 10.0, 20.0):
        agent.q_table[:] = value
        agent.end_episode()
        ends.append(value)
    mean3 = np.mean(ends[:3])                              # 1, 2, 6 -> 3
    expected = mean3 + (10.0 - mean3) / 3                 # then steps of 1 / H
    expected += (20.0 - expected) / 3
    np.testing.assert_allclose(agent.q_average_table, expected)
    np.testing.assert_allclose(agent.q_average_age, 5.0)


def test_the_greedy_policy_reads_the_average_and_learning_reads_q():
    agent = box_agent(q_average=10, epsilon=0.0)
    x = np.array([0.5, 0.5])
    k = agent.quantizer.assign(x)
    agent.q_table[k] = [2.0, 1.0, 0.0]
    agent.end_episode()                                    # Qbar = Q at the first end
    agent.q_table[k] = [0.0, 1.0, 2.0]                     # Q flips; Qbar has not seen it
    assert agent.greedy_action(x) == 0                     # the average
    assert agent.act(x, explore=False) == 0
    assert agent.act(x) == 2                               # the learner acts on Q
    assert agent.greedy_actions(np.array([x]))[0] == 0
    np.testing.assert_array_equal(agent.policy_table, agent.q_average_table)
    plain = box_agent(epsilon=0.0)
    plain.q_table[k] = [0.0, 1.0, 2.0]
    assert plain.greedy_action(x) == 2 and plain.policy_table is plain.q_table


def test_training_is_the_same_number_for_number_with_or_without_it():
    plain = random_walk(box_agent("voda", vq_every=1), steps=1500)
    averaged = random_walk(box_agent("voda", vq_every=1, q_average=50), steps=1500)
    np.testing.assert_array_equal(averaged.q_table, plain.q_table)
    np.testing.assert_array_equal(averaged.quantizer.codevectors, plain.quantizer.codevectors)
    assert averaged.quantizer.K > 2                        # rows were grown, and Qbar kept up
    assert averaged.q_average_table.shape == averaged.q_table.shape
    assert averaged.q_average_age.shape == (averaged.quantizer.K,)
    assert not np.array_equal(averaged.q_average_table, averaged.q_table)


def test_rows_an_event_creates_or_changes_restart_their_average():
    age = np.array([5.0, 7.0, 9.0])
    after = _ages_after(age, [Split(parent=1, child=3), Grow(parent=0, child=4), Merge(keep=0, removed=2)])
    np.testing.assert_array_equal(after, [0.0, 0.0, 0.0, 0.0])  # rows 0, 1, child 3, grown 4
    after = _ages_after(np.array([5.0, 7.0, 9.0]), [Split(parent=2, child=3)])
    np.testing.assert_array_equal(after, [5.0, 7.0, 0.0, 0.0])
    voda = random_walk(box_agent("voda", vq_every=1, q_average=1000), steps=600)
    young = voda.q_average_age < voda.episodes
    assert young.any()                                     # rows grown after the first episode
    voda.q_table[young] = -3.0
    voda.end_episode()                                     # a row's first end: Qbar = Q
    np.testing.assert_allclose(voda.q_average_table[young & (voda.q_average_age == 1)], -3.0)


def test_a_checkpoint_keeps_the_average_and_refuses_a_bad_one(tmp_path):
    agent = random_walk(box_agent("voda", vq_every=1, q_average=20), steps=800)
    path = agent.save(tmp_path / "a.npz")
    back = HybridQAgent.load(path)
    np.testing.assert_array_equal(back.q_average_table, agent.q_average_table)
    np.testing.assert_array_equal(back.q_average_age, agent.q_average_age)
    assert back.q_average == 20
    arrays = load_npz(path)
    arrays["q_average_age"] = -arrays["q_average_age"] - 1.0
    save_npz(tmp_path / "bad.npz", arrays)
    with pytest.raises(CheckpointError, match="q_average_age"):
        HybridQAgent.load(tmp_path / "bad.npz")
    arrays = load_npz(path)
    arrays["q_average_table"] = arrays["q_average_table"][:-1]
    save_npz(tmp_path / "short.npz", arrays)
    with pytest.raises(CheckpointError, match="does not match"):
        HybridQAgent.load(tmp_path / "short.npz")


@pytest.mark.parametrize("kw, match", [({"q_average": -1}, "q_average"),
                                       ({"q_average": 1.5}, "q_average"),
                                       ({"q_average": 5, "soft_temperature": 0.5}, "soft_temperature")])
def test_bad_settings_are_refused(kw, match):
    with pytest.raises(AgentConfigError, match=match):
        box_agent(**kw)


def test_the_batched_path_refuses_it():
    with pytest.raises(AgentConfigError, match="q_average"):
        box_agent(q_average=5).check_batchable()


def test_batched_training_refuses_it_naming_the_field():
    from camp_mujoco.experiments.batched_training import check_batched_config
    from camp_mujoco.experiments.config import ConfigError, load_config
    with pytest.raises(ConfigError, match="agent.q_average"):
        check_batched_config(load_config("voda", ["agent.q_average=5"]))
