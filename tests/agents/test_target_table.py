"""HybridQAgent(target_every=M): targets bootstrap on a copy of Q refreshed every M episodes."""

import json

import numpy as np
import pytest

from box_agents import box_agent, random_walk
from camp_mujoco.agents import AgentConfigError, CheckpointError, HybridQAgent
from camp_mujoco.agents.checkpoint import json_array, load_npz, save_npz
from camp_mujoco.experiments.batched_training import check_batched_config
from camp_mujoco.experiments.config import ConfigError, load_config


def _two_cells(agent):
    x, x2 = np.array([0.5, 0.5]), np.array([1.5, 1.5])
    k, k2 = agent.quantizer.assign(x), agent.quantizer.assign(x2)
    assert k != k2
    return x, x2, k, k2


def test_targets_read_the_frozen_copy_until_the_next_refresh():
    agent = box_agent(target_every=2, alpha=1.0, alpha_decay=1.0, gamma=0.5, epsilon=0.0)
    x, x2, k, k2 = _two_cells(agent)
    agent.q_table[k2] = 8.0                                  # Q moved, Qt has not
    agent.observe(x, 0, 1.0, x2, False)
    assert agent.q_table[k, 0] == pytest.approx(1.0 + 0.5 * 0.0)   # bootstraps on Qt = 0
    agent.end_episode()                                      # episode 1: no refresh
    agent.observe(x, 1, 1.0, x2, False)
    assert agent.q_table[k, 1] == pytest.approx(1.0)
    agent.end_episode()                                      # episode 2: Qt = Q
    np.testing.assert_array_equal(agent.target_table, agent.q_table)
    agent.observe(x, 2, 1.0, x2, False)
    assert agent.q_table[k, 2] == pytest.approx(1.0 + 0.5 * 8.0)
    # without the option the same update bootstraps on Q at once
    plain = box_agent(alpha=1.0, alpha_decay=1.0, gamma=0.5, epsilon=0.0)
    plain.q_table[k2] = 8.0
    plain.observe(x, 0, 1.0, x2, False)
    assert plain.q_table[k, 0] == pytest.approx(5.0)


def test_the_greedy_policy_still_reads_q():
    agent = box_agent(target_every=100, epsilon=0.0)
    x, _, k, _ = _two_cells(agent)
    agent.q_table[k] = [0.0, 3.0, 1.0]
    assert agent.greedy_action(x) == 1 and agent.act(x) == 1
    assert not agent.target_table[k].any()


def test_the_copy_follows_grown_rows_and_changes_learning():
    plain = random_walk(box_agent("voda", vq_every=1), steps=1500)
    frozen = random_walk(box_agent("voda", vq_every=1, target_every=5), steps=1500)
    assert frozen.quantizer.K > 2
    assert frozen.target_table.shape == frozen.q_table.shape
    assert not np.array_equal(frozen.q_table, plain.q_table)


def test_a_checkpoint_keeps_the_copy_and_refuses_a_bad_one(tmp_path):
    agent = random_walk(box_agent("voda", vq_every=1, target_every=7), steps=800)
    back = HybridQAgent.load(agent.save(tmp_path / "a.npz"))
    assert back.target_every == 7
    np.testing.assert_array_equal(back.target_table, agent.target_table)
    arrays = load_npz(tmp_path / "a.npz")
    arrays["target_table"] = arrays["target_table"][:-1]
    save_npz(tmp_path / "bad.npz", arrays)
    with pytest.raises(CheckpointError, match="does not match"):
        HybridQAgent.load(tmp_path / "bad.npz")


def test_refusals_name_the_option():
    with pytest.raises(AgentConfigError, match="target_every"):
        box_agent(target_every=-1)
    with pytest.raises(AgentConfigError, match="soft_temperature"):
        box_agent(target_every=3, soft_temperature=0.5)
    with pytest.raises(AgentConfigError, match="target_every > 0"):
        box_agent(target_every=3).check_batchable()
    with pytest.raises(ConfigError, match="agent.target_every"):
        check_batched_config(load_config("voda", ["agent.target_every=3"]))


def test_target_start_goal_bootstraps_on_q_until_the_first_positive_terminal():
    agent = box_agent(target_every=100, target_start="goal", alpha=1.0, alpha_decay=1.0,
                      gamma=0.5, epsilon=0.0)
    x, x2, k, k2 = _two_cells(agent)
    agent.q_table[k2] = 8.0
    agent.observe(x, 0, 1.0, x2, False)
    assert agent.q_table[k, 0] == pytest.approx(1.0 + 0.5 * 8.0)   # no copy yet: on Q
    agent.observe(x, 1, -100.0, x2, True)                  # a collision does not start it
    agent.end_episode()
    assert not agent.target_live
    agent.observe(x2, 0, 100.0, x, True)                   # the goal: the copy at episode end
    assert not agent.target_live
    agent.end_episode()
    assert agent.target_live
    np.testing.assert_array_equal(agent.target_table, agent.q_table)
    assert agent.target_table[k2].max() == 100.0            # the goal's update is in the copy
    agent.q_table[k2] = 200.0                               # Q moves, the copy does not
    agent.observe(x, 2, 1.0, x2, False)
    assert agent.q_table[k, 2] == pytest.approx(1.0 + 0.5 * 100.0)


def test_target_start_survives_a_checkpoint_mid_episode(tmp_path):
    agent = box_agent(target_every=4, target_start="goal")
    x, x2, _, _ = _two_cells(agent)
    agent.observe(x, 0, 100.0, x2, True)                    # goal seen, episode not ended
    back = HybridQAgent.load(agent.save(tmp_path / "a.npz"))
    assert back.target_start == "goal" and not back.target_live
    back.end_episode()
    assert back.target_live
    arrays = load_npz(tmp_path / "a.npz")
    counters = json.loads(str(arrays["counters"][()]))
    counters["target_live"] = "yes"
    arrays["counters"] = json_array(counters)
    save_npz(tmp_path / "bad.npz", arrays)
    with pytest.raises(CheckpointError, match="counters.target_live"):
        HybridQAgent.load(tmp_path / "bad.npz")
    with pytest.raises(AgentConfigError, match="target_start"):
        box_agent(target_every=4, target_start="first_arrival")
