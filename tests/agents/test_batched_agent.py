"""HybridQAgent's batched path: act_batch / learn_batch against the per-sample act / observe."""

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import AgentConfigError, HybridQAgent, make_quantizer

BOX = spaces.Box(np.zeros(2, np.float32), np.full(2, 4.0, np.float32))
ACTIONS = spaces.Discrete(3)


def _grid_agent(**kw):
    params = dict(alpha=0.5, epsilon=0.0, vq_every=0, seed=7)
    params.update(kw)
    return HybridQAgent(BOX, ACTIONS, make_quantizer("grid", low=[0, 0], high=[4, 4], bins=[2, 2]),
                        **params)


def _transitions(n, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.uniform(0.0, 4.0, (n, 2))
    nxt = np.clip(obs + rng.normal(0.0, 1.0, (n, 2)), 0.0, 4.0)
    return obs, rng.integers(0, 3, n), rng.normal(0.0, 1.0, n), nxt


def test_terminal_batch_with_repeated_pairs_equals_sequential_updates():
    obs, act, rew, nxt = _transitions(64)
    term = np.ones(64, dtype=bool)   # targets are the rewards: the order is all that matters
    seq, bat = _grid_agent(), _grid_agent()
    for i in range(64):
        seq.observe(obs[i], act[i], rew[i], nxt[i], True)
    td = bat.learn_batch(obs, act, rew, nxt, term)
    np.testing.assert_allclose(bat.q_table, seq.q_table, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(bat.visit_counts, seq.visit_counts)
    np.testing.assert_allclose(td, rew - 0.0)          # y - Q_before, Q_before = q_init = 0
    assert bat.steps == seq.steps == 64


def test_bootstrap_targets_come_from_the_table_before_the_batch():
    agent = _grid_agent(gamma=0.9)
    agent.q_table[:] = np.arange(12.0).reshape(4, 3)
    q0 = agent.q_table.copy()
    x = np.array([[0.5, 0.5], [0.5, 0.5], [3.5, 3.5]])      # cells 0, 0, 3
    x2 = np.array([[3.5, 3.5], [0.5, 3.5], [0.5, 0.5]])     # cells 3, 1, 0
    a = np.array([0, 0, 2])
    r = np.array([1.0, -1.0, 2.0])
    agent.learn_batch(x, a, r, x2, np.zeros(3, dtype=bool))
    y = r + 0.9 * np.array([q0[3].max(), q0[1].max(), q0[0].max()])
    expect = q0.copy()
    expect[0, 0] = 0.25 * q0[0, 0] + 0.5 * 0.5 * y[0] + 0.5 * y[1]  # two hits, in row order
    expect[3, 2] = 0.5 * q0[3, 2] + 0.5 * y[2]
    np.testing.assert_allclose(agent.q_table, expect, rtol=1e-12)
    assert agent.visit_counts[0, 0] == 2 and agent.visit_counts.sum() == 3


def test_per_episode_learning_rates_compose_like_sequential_updates():
    agent = _grid_agent(alpha=0.6, alpha_decay=0.5, alpha_min=0.01)
    obs, act, rew, nxt = _transitions(40, seed=2)
    episode = np.random.default_rng(0).integers(0, 6, 40)
    agent.learn_batch(obs, act, rew, nxt, np.ones(40, dtype=bool), episode=episode)
    q = np.zeros((4, 3))
    _, alpha = agent.schedules(episode)
    cells = agent.quantizer.assign(obs)
    for k, a, r, al in zip(cells, act, rew, alpha):   # terminal: targets are the rewards
        q[k, a] += al * (r - q[k, a])
    np.testing.assert_allclose(agent.q_table, q, rtol=1e-12, atol=1e-12)
    eps, alpha = agent.schedules([0, 3])
    np.testing.assert_allclose(alpha, [0.6, 0.075])
    np.testing.assert_allclose(eps, [0.01, 0.01])  # epsilon 0, floored by epsilon_min


def test_many_robots_on_one_pair_never_overshoot_the_targets():
    agent = _grid_agent(alpha=0.9)
    n = 256
    x = np.full((n, 2), 0.5)
    agent.learn_batch(x, np.zeros(n, dtype=int), np.full(n, 10.0), x, np.ones(n, dtype=bool))
    assert 0.0 < agent.q_table[0, 0] <= 10.0 + 1e-9   # summed increments would give 2304


def test_act_batch_is_seeded_epsilon_greedy():
    obs, *_ = _transitions(500)
    greedy = _grid_agent(epsilon=0.0)
    greedy.q_table[:] = np.random.default_rng(1).normal(size=(4, 3))
    np.testing.assert_array_equal(greedy.act_batch(obs), greedy.greedy_actions(obs))
    np.testing.assert_array_equal(greedy.greedy_actions(obs),
                                  [greedy.greedy_action(o) for o in obs])
    a, b = _grid_agent(epsilon=0.5), _grid_agent(epsilon=0.5)
    for agent in (a, b):
        agent.q_table[:] = greedy.q_table
    acts = a.act_batch(obs)
    np.testing.assert_array_equal(acts, b.act_batch(obs))            # same seed, same actions
    explored = acts != greedy.greedy_actions(obs)
    assert 0.2 < explored.mean() < 0.45        # epsilon 0.5, of which 1/3 hit the greedy one
    assert not np.array_equal(a.act_batch(obs), acts)                 # the generator moved on
    assert set(_grid_agent(epsilon=1.0).act_batch(obs).tolist()) == {0, 1, 2}


def test_learn_batch_feeds_the_quantizer_the_states_the_per_sample_path_would():
    obs, act, rew, nxt = _transitions(8, seed=3)

    def agent():
        svq = make_quantizer("svq", dim=2, init="grid", low=[0, 0], high=[4, 4], bins=[3, 3])
        return HybridQAgent(BOX, ACTIONS, svq, vq_every=4, vq_step=0.2, vq_step_decay=0.9,
                            alpha_decay=0.99, seed=1)

    bat = agent()
    bat.learn_batch(obs, act, rew, nxt, np.zeros(8, dtype=bool))
    ref = make_quantizer("svq", dim=2, init="grid", low=[0, 0], high=[4, 4], bins=[3, 3])
    ref.update_batch(obs[[3, 7]], step_size=0.2)      # transitions 4 and 8 are due
    np.testing.assert_allclose(bat.quantizer.mu, ref.mu, rtol=0, atol=1e-15)


def test_voda_agent_learns_in_batches_grows_and_round_trips(tmp_path):
    def agent():
        voda = make_quantizer("voda", dim=2, K_max=20, T_max=4.0, T_min=0.5, max_level_steps=40,
                              conv_tol=1e-12, split_test=False, pace=False, novelty_radius=0.8,
                              anneal_K_max=2)
        return HybridQAgent(BOX, ACTIONS, voda, vq_every=2, replay_capacity=500,
                            vq_replay_batch=4, epsilon=1.0, seed=5)

    runs = []
    for _ in range(2):
        a = agent()
        for step in range(30):
            obs, _, rew, nxt = _transitions(16, seed=step)
            a.learn_batch(obs, a.act_batch(obs), rew, nxt, np.zeros(16, dtype=bool))
        runs.append(a)
    a, b = runs
    assert a.quantizer.K > 2 and a.q_table.shape == (a.quantizer.K, 3)
    np.testing.assert_array_equal(a.q_table, b.q_table)
    np.testing.assert_array_equal(a.quantizer.mu, b.quantizer.mu)
    a.save(tmp_path / "a.npz")
    c = HybridQAgent.load(tmp_path / "a.npz")
    obs, _, rew, nxt = _transitions(16, seed=99)
    for agent_ in (a, c):
        agent_.learn_batch(obs, agent_.act_batch(obs), rew, nxt, np.zeros(16, dtype=bool))
    np.testing.assert_array_equal(a.q_table, c.q_table)


@pytest.mark.parametrize("option", [{"hold_action": True},
                                    {"replay_capacity": 10, "replay_batch": 2},
                                    {"use_action_mask": True}])
def test_options_without_a_batched_form_are_named(option):
    agent = _grid_agent(**option)
    obs, act, rew, nxt = _transitions(4)
    with pytest.raises(AgentConfigError, match="per-sample"):
        agent.act_batch(obs)
    named = "replay_batch" if "replay_batch" in option else next(iter(option))
    with pytest.raises(AgentConfigError, match=named):
        agent.learn_batch(obs, act, rew, nxt, np.zeros(4, dtype=bool))


def test_learn_batch_rejects_bad_batches():
    agent = _grid_agent()
    obs, act, rew, nxt = _transitions(4)
    with pytest.raises(ValueError, match="share N"):
        agent.learn_batch(obs, act[:3], rew, nxt, np.zeros(4, dtype=bool))
    with pytest.raises(ValueError, match="action space"):
        agent.learn_batch(obs, act + 5, rew, nxt, np.zeros(4, dtype=bool))
    bad = obs.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        agent.act_batch(bad)


@pytest.mark.parametrize("n", [3, 7, 12])
def test_replay_add_batch_equals_adds_in_order(n):
    from camp_mujoco.agents import ReplayBuffer

    obs, act, rew, nxt = _transitions(n, seed=4)
    term = np.arange(n) % 2 == 0
    prio = np.abs(rew)
    one, many = ReplayBuffer(5, 2), ReplayBuffer(5, 2)
    for buf in (one, many):
        buf.add(obs[0], 1, 0.5, nxt[0], False, priority=0.1)  # start mid-ring
    for i in range(n):
        one.add(obs[i], act[i], rew[i], nxt[i], term[i], priority=prio[i])
    many.add_batch(obs, act, rew, nxt, term, prio)
    for key, value in one.get_state().items():
        np.testing.assert_array_equal(value, many.get_state()[key])


def test_visit_count_step_sizes_take_the_running_mean_of_a_pairs_targets():
    agent = _grid_agent(alpha=0.1, alpha_count=True, q_init=100.0)
    x = np.array([0.5, 0.5])
    targets = [4.0, -2.0, 7.0, 1.0]
    for y in targets:                       # terminal: the target is the reward
        agent.observe(x, 0, y, x, True)
    # steps 1, 1/2, 1/3, 1/4 (all above alpha = 0.1): the optimism is gone after one try
    assert agent.q_table[0, 0] == pytest.approx(np.mean(targets), rel=1e-12)
    assert agent.q_table[0, 1] == 100.0     # an untried action keeps its initial value
    for _ in range(20):                     # from the 10th visit on, alpha = 0.1 again
        agent.observe(x, 0, 50.0, x, True)
    q_seq = np.mean(targets)
    for n in range(5, 25):
        q_seq += max(0.1, 1.0 / n) * (50.0 - q_seq)
    assert agent.q_table[0, 0] == pytest.approx(q_seq, rel=1e-12)


def test_visit_count_step_sizes_compose_in_a_batch_like_sequential_updates():
    obs, act, rew, nxt = _transitions(64, seed=3)
    term = np.ones(64, dtype=bool)
    seq = _grid_agent(alpha=0.05, alpha_count=True, q_init=30.0)
    bat = _grid_agent(alpha=0.05, alpha_count=True, q_init=30.0)
    for agent in (seq, bat):                # some pairs seen before the batch
        agent.observe(obs[0], act[0], 1.0, nxt[0], True)
        agent.observe(obs[1], act[1], -1.0, nxt[1], True)
    for i in range(64):
        seq.observe(obs[i], act[i], rew[i], nxt[i], True)
    bat.learn_batch(obs, act, rew, nxt, term)
    np.testing.assert_allclose(bat.q_table, seq.q_table, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(bat.visit_counts, seq.visit_counts)
    off = _grid_agent(alpha=0.05, q_init=30.0)
    off.learn_batch(obs, act, rew, nxt, term)
    assert not np.allclose(off.q_table, bat.q_table)  # the option changes the learner


def test_alpha_count_is_checked_and_round_trips(tmp_path):
    with pytest.raises(AgentConfigError, match="alpha_count"):
        _grid_agent(alpha_count="yes")
    agent = _grid_agent(alpha_count=True)
    agent.observe(np.array([0.5, 0.5]), 0, 3.0, np.array([0.5, 0.5]), True)
    loaded = HybridQAgent.load(agent.save(tmp_path / "a.npz"))
    assert loaded.alpha_count is True
    np.testing.assert_array_equal(loaded.q_table, agent.q_table)
