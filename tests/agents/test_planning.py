"""Planning on the aggregate (``HybridQAgent(plan_every=, plan_sweeps=)``): value iteration
on the model of the replay buffer, against a hand-written fixed point; the pairs without
data; the schedule; the settings' checks."""

import numpy as np
import pytest

from camp_mujoco.agents import AgentConfigError

from box_agents import box_agent, random_walk

GAMMA = 0.9


def _planner(**kw):
    return box_agent(replay_capacity=1000, gamma=GAMMA, **{"plan_sweeps": 500, **kw})


def _feed(agent, transitions):
    for x, a, r, x2, done in transitions:
        agent.replay.add(np.array(x, float), a, r, np.array(x2, float), done)


def test_a_plan_sets_each_pair_with_data_to_the_fixed_point_of_its_model():
    agent = _planner()
    c = [(0.5, 0.5), (1.5, 0.5), (2.5, 0.5), (3.5, 0.5)]  # four cells along the bottom row
    k = [int(agent.quantizer.assign(np.array(p))) for p in c]
    _feed(agent, [(c[0], 0, -1.0, c[1], False), (c[1], 0, -1.0, c[2], False),
                  (c[2], 0, 10.0, c[3], True),
                  # from cell 1, action 1: twice back to cell 0, once a collision (-5)
                  (c[1], 1, -1.0, c[0], False), (c[1], 1, -1.0, c[0], False),
                  (c[1], 1, -5.0, c[1], True)])
    before = agent.q_table.copy()
    agent.plan()
    q = agent.q_table
    v2 = 10.0
    v1 = max(-1.0 + GAMMA * v2, q[k[1], 1])
    assert q[k[2], 0] == pytest.approx(v2)
    assert q[k[1], 0] == pytest.approx(-1.0 + GAMMA * v2)
    # pair (0, 0) bootstraps on cell 1's best action
    assert q[k[0], 0] == pytest.approx(-1.0 + GAMMA * v1)
    # (1, 1): mean reward -7/3, two of three transitions go on to cell 0
    v0 = max(q[k[0], 0], before[k[0], 1:].max())
    assert q[k[1], 1] == pytest.approx(-7.0 / 3.0 + GAMMA * (2.0 / 3.0) * v0)
    untouched = np.ones(q.shape, bool)
    untouched[[k[0], k[1], k[2], k[1]], [0, 0, 0, 1]] = False
    np.testing.assert_array_equal(q[untouched], before[untouched])


def test_plans_run_every_plan_every_episodes_and_never_without_data():
    agent = _planner(plan_every=2)
    agent.plan()  # an empty buffer: nothing happens
    np.testing.assert_array_equal(agent.q_table, np.zeros(agent.q_table.shape))
    plans, plan = [], agent.plan
    agent.plan = lambda: (plans.append(agent.episodes), plan())
    random_walk(agent, steps=300)
    assert agent.episodes >= 4 and plans == list(range(2, agent.episodes + 1, 2))
    plan()
    planned = agent.q_table.copy()
    plan()  # the same buffer and codebook: the same fixed point (to the sweeps)
    np.testing.assert_allclose(agent.q_table, planned, atol=1e-9)
    assert agent.get_params()["plan_every"] == 2 and agent.get_params()["plan_sweeps"] == 500


@pytest.mark.parametrize("kw, field", [(dict(plan_every=-1, replay_capacity=10), "plan_every"),
                                       (dict(plan_every=1, plan_sweeps=0, replay_capacity=10), "plan_sweeps"),
                                       (dict(plan_every=1), "replay_capacity")])
def test_bad_planning_settings_name_the_field(kw, field):
    with pytest.raises(AgentConfigError, match=field):
        box_agent(**kw)


def test_planning_is_per_sample_only():
    with pytest.raises(AgentConfigError, match="plan_every"):
        _planner(plan_every=1).check_batchable()


def test_a_partial_plan_moves_q_that_fraction_of_the_way_to_the_full_one():
    full, part = _planner(), _planner(plan_step=0.25)
    walk = random_walk(_planner(), steps=300)
    for agent in (full, part):
        agent.q_table = walk.q_table.copy()
        agent.replay.set_state(walk.replay.get_state())
    full.plan()
    part.plan()
    np.testing.assert_allclose(part.q_table, walk.q_table + 0.25 * (full.q_table - walk.q_table),
                               atol=1e-12)
    assert not np.allclose(full.q_table, walk.q_table)
    with pytest.raises(AgentConfigError, match="plan_step"):
        _planner(plan_step=0.0)


def test_plan_start_goal_waits_for_the_first_arrival_and_survives_a_checkpoint(tmp_path):
    from camp_mujoco.agents import HybridQAgent

    agent = _planner(plan_every=1, plan_start="goal")
    plans, plan = [], agent.plan
    agent.plan = lambda: (plans.append(agent.episodes), plan())
    x, x2 = np.array([0.5, 0.5]), np.array([1.5, 0.5])
    agent.observe(x, 0, -1.0, x2, True)  # a collision: no arrival
    agent.end_episode()
    assert plans == [] and not agent.plan_live
    agent.observe(x, 0, 10.0, x2, True)  # the goal
    agent.end_episode()
    assert plans == [2] and agent.plan_live
    restored = HybridQAgent.load(agent.save(tmp_path / "agent.npz"))
    assert restored.plan_live and restored.plan_start == "goal"
    with pytest.raises(AgentConfigError, match="plan_start"):
        _planner(plan_start="later")
