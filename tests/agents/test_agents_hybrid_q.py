"""HybridQAgent: one Q update by hand, events, determinism, checkpoints, input errors."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import (
    AgentConfigError,
    CheckpointError,
    GridQuantizer,
    HybridQAgent,
    ObservationError,
    make_quantizer,
)

BOX2 = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64)


def _grid_agent(**kw):
    q = GridQuantizer(low=[-1, -1], high=[1, 1], bins=[2, 2])  # cells: 0:(-,-) 1:(-,+) 2:(+,-) 3:(+,+)
    return HybridQAgent(BOX2, spaces.Discrete(2), q, vq_every=0, **kw)


def test_grid_assign_by_hand():
    q = GridQuantizer(low=[0, 0], high=[4, 2], bins=[4, 2])
    assert q.K == 8
    assert q.assign(np.array([2.5, 1.5])) == 2 * 2 + 1
    np.testing.assert_array_equal(q.assign(np.array([[0.1, 0.1], [9.0, -3.0]])), [0, 6])  # clipped
    np.testing.assert_allclose(q.codevectors[5], [2.5, 1.5])


def test_jittered_grid_is_a_seeded_voronoi_partition_of_moved_centres(tmp_path):
    plain = GridQuantizer(low=[0, 0], high=[40, 20], bins=[4, 2])
    x = np.random.default_rng(1).uniform([-5, -5], [45, 25], size=(2000, 2))
    np.testing.assert_array_equal(GridQuantizer([0, 0], [40, 20], [4, 2], jitter=0.0).assign(x),
                                  plain.assign(x))
    q = GridQuantizer(low=[0, 0], high=[40, 20], bins=[4, 2], jitter=0.5, jitter_seed=7)
    assert q.K == plain.K == 8
    moved = q.codevectors - plain.codevectors  # within a quarter cell (10 x 10 m) each way
    assert np.all(np.abs(moved) <= 0.25 * np.array([10.0, 10.0])) and np.abs(moved).min() > 0
    nearest = np.argmin(((x[:, None, :] - q.codevectors[None]) ** 2).sum(axis=2), axis=1)
    np.testing.assert_array_equal(q.assign(x), nearest)
    assert q.assign(x[3]) == nearest[3]
    assert (q.assign(x) != plain.assign(x)).any()  # the boundaries moved
    again = GridQuantizer(low=[0, 0], high=[40, 20], bins=[4, 2], jitter=0.5, jitter_seed=7)
    other = GridQuantizer(low=[0, 0], high=[40, 20], bins=[4, 2], jitter=0.5, jitter_seed=8)
    np.testing.assert_array_equal(again.codevectors, q.codevectors)
    assert not np.array_equal(other.codevectors, q.codevectors)
    agent = HybridQAgent(spaces.Box(-50.0, 50.0, shape=(2,)), spaces.Discrete(2), q, vq_every=0,
                         seed=3)
    loaded = HybridQAgent.load(agent.save(tmp_path / "jitter.npz"))
    assert loaded.quantizer.get_params() == q.get_params()
    np.testing.assert_array_equal(loaded.quantizer.assign(x), q.assign(x))
    for bad in ({"jitter": 1.0}, {"jitter": -0.1}, {"jitter": True}, {"jitter_seed": -1},
                {"jitter_metric": "manhattan"}):
        with pytest.raises(AgentConfigError, match=next(iter(bad))):
            GridQuantizer([0, 0], [1, 1], [2, 2], **bad)


def test_the_chebyshev_jittered_grid_assigns_to_the_nearest_centre_in_the_max_norm(tmp_path):
    x = np.random.default_rng(2).uniform([-5, -5], [45, 25], size=(2000, 2))
    q = GridQuantizer([0, 0], [40, 20], [4, 2], jitter=0.5, jitter_seed=7, jitter_metric="chebyshev")
    euclid = GridQuantizer([0, 0], [40, 20], [4, 2], jitter=0.5, jitter_seed=7)
    np.testing.assert_array_equal(q.codevectors, euclid.codevectors)  # the same centres
    nearest = np.abs(x[:, None, :] - q.codevectors[None]).max(axis=2).argmin(axis=1)
    np.testing.assert_array_equal(q.assign(x), nearest)
    assert [q.assign(row) for row in x[:50]] == list(nearest[:50])
    assert (q.assign(x) != euclid.assign(x)).any()
    agent = HybridQAgent(spaces.Box(-50.0, 50.0, shape=(2,)), spaces.Discrete(2), q, vq_every=0)
    loaded = HybridQAgent.load(agent.save(tmp_path / "cheb.npz"))
    assert loaded.quantizer.jitter_metric == "chebyshev"


def test_one_q_update_by_hand():
    agent = _grid_agent(alpha=0.5, gamma=0.9)
    agent.q_table[3] = [1.0, 2.0]
    td = agent.observe([-0.5, -0.5], 1, 1.0, [0.5, 0.5], False)
    # target = 1 + 0.9 * max(1, 2) = 2.8; Q = 0 + 0.5 * (2.8 - 0) = 1.4
    assert td == pytest.approx(2.8)
    assert agent.q_table[0, 1] == pytest.approx(1.4)
    assert agent.visit_counts[0, 1] == 1
    agent.observe([-0.5, -0.5], 1, 1.0, [0.5, 0.5], True)  # terminal: target = r = 1
    assert agent.q_table[0, 1] == pytest.approx(1.4 + 0.5 * (1.0 - 1.4))
    assert agent.greedy_action([-0.5, -0.5]) == 1


def test_schedules_decay_per_episode():
    agent = _grid_agent(alpha=0.5, alpha_decay=0.9, alpha_min=0.3, epsilon=1.0, epsilon_decay=0.5,
                        epsilon_min=0.2)
    agent.end_episode()
    assert agent.alpha == pytest.approx(0.45) and agent.epsilon == pytest.approx(0.5)
    agent.end_episode()
    agent.end_episode()
    assert agent.alpha == pytest.approx(0.3645) and agent.epsilon == pytest.approx(0.2)
    for _ in range(10):
        agent.end_episode()
    assert agent.alpha == pytest.approx(0.3)


def test_svq_update_by_hand_through_the_agent():
    q = make_quantizer("svq", dim=2, init="array", codevectors=[[0.0, 0.0], [1.0, 1.0]])
    agent = HybridQAgent(BOX2, spaces.Discrete(2), q, vq_every=1, vq_step=0.5, vq_step_decay=0.5,
                         alpha_decay=0.9)
    agent.observe([0.2, 0.4], 0, 0.0, [0.2, 0.4], False)
    np.testing.assert_allclose(q.codevectors, [[0.1, 0.2], [1.0, 1.0]])  # mu0 += 0.5 (x - mu0)


def test_som_update_by_hand():
    q = make_quantizer("som", dim=1, lattice=[3], init="array", codevectors=[[0.0], [1.0], [2.0]],
                       sigma0=1.0, sigma_decay=1.0)
    q.update(np.array([0.0]), step_size=0.5)
    # winner 0; lattice distances 0,1,2 -> w = 1, e^-1/2, e^-2
    w = np.exp(-np.array([0.0, 1.0, 4.0]) / 2.0)
    np.testing.assert_allclose(q.codevectors[:, 0], [0.0, 1.0 - 0.5 * w[1], 2.0 - 1.0 * w[2]])


def _train(agent, env, episodes, first_episode=0):
    for ep in range(first_episode, first_episode + episodes):
        obs, _ = env.reset(seed=1000 + ep)
        while True:
            a = agent.act(obs)
            nobs, r, term, trunc, _ = env.step(a)
            agent.observe(obs, a, r, nobs, term)
            obs = nobs
            if term or trunc:
                break
        agent.end_episode()


def _oda_agent(seed, **kw):
    env = gym.make("CartPole-v1")
    q = make_quantizer("oda", dim=4, K_max=16, T_max=9.0, T_min=1e-2, divergence="mahalanobis")
    return env, HybridQAgent(env.observation_space, env.action_space, q, vq_every=2, seed=seed,
                             replay_capacity=64, replay_batch=2, **kw)


def test_same_seed_same_q_table_and_codevectors():
    env1, a1 = _oda_agent(7)
    env2, a2 = _oda_agent(7)
    _train(a1, env1, 25)
    _train(a2, env2, 25)
    assert a1.quantizer.K > 1
    np.testing.assert_array_equal(a1.q_table, a2.q_table)
    np.testing.assert_array_equal(a1.quantizer.codevectors, a2.quantizer.codevectors)
    env3, a3 = _oda_agent(8)
    _train(a3, env3, 25)
    assert a3.q_table.shape != a1.q_table.shape or not np.array_equal(a3.q_table, a1.q_table)


@pytest.mark.parametrize("name", ["oda", "som"])
def test_save_load_continue_equals_uninterrupted(tmp_path, name):
    def make(seed):
        env = gym.make("CartPole-v1")
        if name == "oda":
            q = make_quantizer("oda", dim=4, K_max=16, T_max=9.0, T_min=1e-2, update_mode="sequential")
            kw = dict(normalize=True, vq_every=2)
        else:
            q = make_quantizer("som", dim=4, lattice=[3, 3], init="uniform", low=-2, high=2)
            kw = dict(normalize=True, vq_every=3, replay_capacity=50, replay_batch=1, vq_replay_batch=4)
        return env, HybridQAgent(env.observation_space, env.action_space, q, seed=seed, **kw)

    env, full = make(3)
    _train(full, env, 30)
    env, part = make(3)
    _train(part, env, 12)
    path = part.save(tmp_path / "agent.npz")
    resumed = HybridQAgent.load(path)
    _train(resumed, env, 18, first_episode=12)
    np.testing.assert_array_equal(resumed.q_table, full.q_table)
    np.testing.assert_array_equal(resumed.visit_counts, full.visit_counts)
    np.testing.assert_array_equal(resumed.quantizer.codevectors, full.quantizer.codevectors)
    assert resumed.epsilon == full.epsilon and resumed.steps == full.steps
    assert resumed.rng.random() == full.rng.random()


def test_corrupt_and_foreign_checkpoints_name_the_file(tmp_path):
    bad = tmp_path / "broken.npz"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(CheckpointError, match="broken.npz"):
        HybridQAgent.load(bad)
    with pytest.raises(CheckpointError, match="missing.npz"):
        HybridQAgent.load(tmp_path / "missing.npz")
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(CheckpointError, match="other.npz"):
        HybridQAgent.load(other)
    agent = _grid_agent()
    good = agent.save(tmp_path / "good.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="truncated.npz"):
        HybridQAgent.load(truncated)


def test_bad_observations_raise():
    agent = _grid_agent()
    with pytest.raises(ObservationError, match="shape"):
        agent.act(np.zeros(3))
    with pytest.raises(ObservationError, match="NaN"):
        agent.observe([0.0, np.nan], 0, 1.0, [0.0, 0.0], False)
    with pytest.raises(ObservationError, match="NaN"):
        agent.greedy_action([np.nan, 0.0])
    with pytest.raises(ObservationError, match="action"):
        agent.observe([0.0, 0.0], 5, 1.0, [0.0, 0.0], False)


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": 1.5}, "alpha"),
        ({"epsilon_decay": 0.0}, "epsilon_decay"),
        ({"gamma": -0.1}, "gamma"),
        ({"vq_step": 2.0}, "vq_step"),
        ({"replay_batch": 4}, "replay_capacity"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_agent_hyperparameters_raise(kw, field):
    with pytest.raises(AgentConfigError, match=field):
        _grid_agent(**kw)


def test_two_timescale_condition_enforced():
    q = make_quantizer("svq", dim=2, init="array", codevectors=[[0.0, 0.0]])
    with pytest.raises(AgentConfigError, match="two-timescale"):
        HybridQAgent(BOX2, spaces.Discrete(2), q, vq_step_decay=0.999, alpha_decay=0.99)


def test_wrong_dimension_and_spaces_raise():
    q = make_quantizer("oda", dim=3)
    with pytest.raises(AgentConfigError, match="dim"):
        HybridQAgent(BOX2, spaces.Discrete(2), q)
    with pytest.raises(AgentConfigError, match="Discrete"):
        HybridQAgent(BOX2, spaces.Box(-1, 1, shape=(1,)), make_quantizer("oda", dim=2))


def test_make_quantizer_rejects_unknown_names_and_params():
    with pytest.raises(AgentConfigError, match="unknown quantizer"):
        make_quantizer("kmeans")
    with pytest.raises(AgentConfigError, match="Kmax"):
        make_quantizer("oda", dim=2, Kmax=4)
    with pytest.raises(AgentConfigError, match="step_size"):
        make_quantizer("svq", dim=2, init="array", codevectors=[[0, 0]], step_size=0.0)
    with pytest.raises(AgentConfigError, match="high must exceed low"):
        make_quantizer("grid", low=[0, 0], high=[1, 0], bins=2)
