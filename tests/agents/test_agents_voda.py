"""Value-aware ODA (voda) and the agent hooks it needs: equality with ODA when its mechanisms
are off, the value test on hand-made TD errors, novelty growth with fresh Q rows, the auto
radius, prioritised sampling, held actions, count bonus, checkpoints."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import (
    AgentConfigError,
    HybridQAgent,
    ODAQuantizer,
    ReplayBuffer,
    ValueAwareODAQuantizer,
    apply_events,
    make_quantizer,
)
from camp_mujoco.agents.quantizers import Grow, Split
from camp_mujoco.agents.quantizers.voda import split_directions

ODA_PARAMS = dict(K_max=16, T_max=4.0, T_min=0.05, gamma=0.7, perturb=1.0, merge_threshold=0.1,
                  conv_tol=1e-12, max_level_steps=200, seed=3)
OFF = dict(split_test=False, pace=False, refine_every=0, novelty_radius=0.0)


def _islands(n, rng):
    centres = np.array([[-2.0, -2.0], [2.0, -2.0], [0.0, 2.5]])
    return centres[rng.integers(0, 3, n)] + 0.3 * rng.standard_normal((n, 2))


def test_voda_with_every_mechanism_off_is_oda_number_for_number():
    x = _islands(6000, np.random.default_rng(0))
    oda, voda = ODAQuantizer(2, **ODA_PARAMS), ValueAwareODAQuantizer(2, **ODA_PARAMS, **OFF)
    voda.bind(4)
    ev_oda, ev_voda = [], []
    for chunk in np.array_split(x, 60):
        ev_oda += oda.update(chunk)
        ev_voda += voda.update(chunk)
        for row in chunk[:3]:  # TD reports must not change anything when the mechanisms are off
            voda.observe_td(row, int(voda.assign(row)), 1, 5.0)
    assert oda.K > 3
    np.testing.assert_array_equal(voda.mu, oda.mu)
    np.testing.assert_array_equal(voda.rho, oda.rho)
    assert ev_voda == ev_oda and voda.history == oda.history


def test_split_directions_are_unit_axes_and_diagonals():
    d = split_directions(2)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    assert d.shape == (4, 2)
    assert split_directions(6).shape == (6, 6)  # axes only above d = 4


def _filled(td_of_x, n=400, seed=0, **kw):
    q = ValueAwareODAQuantizer(2, K_max=8, init_codevector=[0.0, 0.0], **kw)
    q.bind(2)
    rng = np.random.default_rng(seed)
    for x in rng.uniform(-1, 1, size=(n, 2)):
        q.observe_td(x, 0, int(rng.integers(2)), td_of_x(x))
    return q


def test_value_test_finds_a_step_in_the_td_errors_and_its_direction():
    # TD errors that jump across x = 0 (a collision boundary), plus noise
    noise = np.random.default_rng(1)
    q = _filled(lambda x: (10.0 if x[0] > 0 else -10.0) + noise.normal(), split_min_f=3.0)
    qualifies, best = q.split_scores()
    assert qualifies[0] and best[0] == 0  # the x axis
    # the same noise without a step does not qualify
    q0 = _filled(lambda x: noise.normal(), split_min_f=3.0)
    assert not q0.split_scores()[0][0]
    # a step smaller than split_min_diff does not qualify either
    q1 = _filled(lambda x: 0.5 if x[1] > 0 else -0.5, split_min_f=3.0, split_min_diff=2.0)
    assert not q1.split_scores()[0][0]


def test_refinement_splits_a_frozen_cell_along_the_step():
    q = _filled(lambda x: 10.0 if x[1] > 0 else -10.0, split_min_f=3.0, refine_every=1,
                T_max=1.0, T_min=0.5, max_level_steps=1)
    q.done = True
    events = q.update(np.array([0.0, 0.0]))
    assert events == [Split(0, 1)]
    # children on either side of y = 0, same x
    assert np.sign(q.mu[0, 1]) == -np.sign(q.mu[1, 1]) and abs(q.mu[0, 0] - q.mu[1, 0]) < 1e-9
    assert q._n.shape[0] == 2 and q._n.sum() == 0.0  # statistics follow the split


def test_novelty_growth_places_a_codevector_with_a_fresh_q_row():
    box = spaces.Box(0.0, 10.0, shape=(2,), dtype=np.float64)
    q = make_quantizer("voda", dim=2, K_max=4, T_max=1.0, T_min=0.5, novelty_radius=2.0,
                       init_codevector=[1.0, 1.0], max_level_steps=10**6, split_test=False, pace=False)
    agent = HybridQAgent(box, spaces.Discrete(3), q, vq_every=1, q_init=0.0)
    agent.q_table[:] = -50.0  # what the agent learnt near (1, 1)
    agent.observe([1.2, 1.0], 0, -1.0, [1.5, 1.0], False)  # near: nothing grows
    assert q.K <= 2  # (annealing may duplicate the first codevector, never grow)
    k_before = q.K
    agent.observe([8.0, 8.0], 0, -1.0, [8.5, 8.0], False)  # far from every codevector
    assert q.K == k_before + 1
    np.testing.assert_allclose(q.mu[-1], [8.0, 8.0])
    np.testing.assert_array_equal(agent.q_table[-1], [0.0, 0.0, 0.0])  # not the parent's -50
    assert agent.visit_counts[-1].sum() == 0


def test_grow_event_rule():
    q, n = np.array([[1.0, 2.0]]), np.array([[3.0, 4.0]])
    q2, n2 = apply_events(q, n, [Grow(0, 1)], fresh_value=7.0)
    np.testing.assert_array_equal(q2, [[1.0, 2.0], [7.0, 7.0]])
    np.testing.assert_array_equal(n2, [[3.0, 4.0], [0.0, 0.0]])
    with pytest.raises(ValueError):
        apply_events(q, n, [Grow(0, 3)])


def test_auto_radius_is_the_covering_radius_of_the_box():
    q = ValueAwareODAQuantizer(2, K_max=150, novelty_radius="auto")
    q.bind(8, [0.0, 0.0], [40.0, 40.0])
    # hexagonal covering: K cells of area (3 sqrt 3 / 2) r^2 tile the 1600 m^2 box
    assert 150 * 1.5 * np.sqrt(3) * q._radius ** 2 == pytest.approx(1600.0)
    with pytest.raises(AgentConfigError, match="auto"):
        ValueAwareODAQuantizer(2, novelty_radius="auto").bind(8, [-np.inf, 0.0], [np.inf, 1.0])


@pytest.mark.parametrize("params, field", [
    (dict(split_min_samples=0), "split_min_samples"), (dict(pace_tol=1.0), "pace_tol"),
    (dict(anneal_K_max=100, K_max=50), "anneal_K_max"), (dict(split_test="yes"), "split_test"),
    (dict(novelty_radius=-1.0), "novelty_radius"), (dict(refine_every=10, track_step=0.1), "refine_every"),
])
def test_bad_voda_hyperparameters_name_the_field(params, field):
    with pytest.raises(AgentConfigError, match=field):
        make_quantizer("voda", dim=2, **params)


def test_prioritised_sampling_follows_the_priorities():
    buf = ReplayBuffer(4, 1)
    for i, p in enumerate([0.0, 1.0, 3.0, 0.0]):
        buf.add([float(i)], 0, 0.0, [0.0], False, priority=p)
    idx = buf.sample_prioritized(40000, np.random.default_rng(0), exponent=1.0)
    freq = np.bincount(idx, minlength=4) / idx.size
    expected = np.array([1e-3, 1.001, 3.001, 1e-3]) / 4.004
    np.testing.assert_allclose(freq, expected, atol=0.01)
    state = buf.get_state()
    state.pop("priority")  # a checkpoint from before priorities existed
    buf.set_state(state)
    assert buf.priority.sum() == 0.0


def test_held_action_gives_one_smdp_update_when_the_cell_changes():
    from camp_mujoco.agents import GridQuantizer

    q = GridQuantizer(low=[0.0], high=[2.0], bins=[2])  # cells [0, 1) and [1, 2]
    box = spaces.Box(0.0, 2.0, shape=(1,), dtype=np.float64)
    agent = HybridQAgent(box, spaces.Discrete(2), q, vq_every=0, epsilon=0.0, epsilon_min=0.0,
                         alpha=1.0, gamma=0.5, hold_action=True)
    agent.q_table[1] = [4.0, 0.0]
    assert agent.act([0.1]) == 0
    assert agent.observe([0.1], 0, 1.0, [0.5], False) == 0.0  # still in cell 0: no update
    agent.q_table[0] = [0.0, 9.0]  # the held action is kept while in the cell
    assert agent.act([0.5]) == 0
    td = agent.observe([0.5], 0, 1.0, [1.5], False)  # leaves: R = 1 + 0.5, bootstrap 0.25 * 4
    assert td == pytest.approx(2.5)
    assert agent.q_table[0, 0] == pytest.approx(2.5) and agent.visit_counts[0, 0] == 1
    with pytest.raises(AgentConfigError, match="hold_action"):
        HybridQAgent(box, spaces.Discrete(2), q, hold_action=True, replay_capacity=5, replay_batch=1)


def test_count_bonus_prefers_untried_actions_while_exploring_only():
    from camp_mujoco.agents import GridQuantizer

    q = GridQuantizer(low=[0.0], high=[1.0], bins=[1])
    box = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64)
    agent = HybridQAgent(box, spaces.Discrete(2), q, vq_every=0, epsilon=0.0, epsilon_min=0.0,
                         explore_bonus=10.0)
    agent.q_table[0] = [1.0, 0.0]
    agent.visit_counts[0] = [99.0, 0.0]
    assert agent.act([0.5], explore=True) == 1   # 1 + 10/10 < 0 + 10/1
    assert agent.act([0.5], explore=False) == 0  # greedy never adds it


def test_voda_agent_checkpoint_resumes_exactly(tmp_path):
    def make():
        env = gym.make("CartPole-v1")
        q = make_quantizer("voda", dim=4, K_max=24, T_max=9.0, T_min=0.1, split_test=True,
                           split_min_f=1.0, split_min_samples=5, refine_every=20,
                           novelty_radius=1.5, max_level_steps=100)
        return env, HybridQAgent(env.observation_space, env.action_space, q, seed=5, vq_every=2,
                                 replay_capacity=200, vq_replay_batch=4, vq_priority=1.0)

    def train(agent, env, episodes, first=0):
        for e in range(first, first + episodes):
            obs, _ = env.reset(seed=e)
            done = False
            while not done:
                a = agent.act(obs)
                nxt, r, term, trunc, _ = env.step(a)
                agent.observe(obs, a, r, nxt, term)
                obs, done = nxt, term or trunc
            agent.end_episode()

    env, full = make()
    train(full, env, 30)
    env, part = make()
    train(part, env, 12)
    resumed = HybridQAgent.load(part.save(tmp_path / "voda.npz"))
    train(resumed, env, 18, first=12)
    assert full.quantizer.K > 1
    np.testing.assert_array_equal(resumed.q_table, full.q_table)
    np.testing.assert_array_equal(resumed.quantizer.codevectors, full.quantizer.codevectors)
    np.testing.assert_array_equal(resumed.quantizer._n, full.quantizer._n)


def test_masks_restrict_exploration_greedy_and_bootstrap():
    from camp_mujoco.agents import GridQuantizer

    q = GridQuantizer(low=[0.0], high=[2.0], bins=[2])
    box = spaces.Box(0.0, 2.0, shape=(1,), dtype=np.float64)
    agent = HybridQAgent(box, spaces.Discrete(3), q, vq_every=0, alpha=1.0, gamma=0.5,
                         epsilon=1.0, epsilon_min=1.0, use_action_mask=True)
    agent.q_table[1] = [10.0, 2.0, 0.0]
    mask = np.array([0, 1, 1], dtype=np.int8)
    assert {agent.act([0.5], mask=mask) for _ in range(200)} == {1, 2}   # exploring: allowed only
    assert agent.greedy_action([1.5], mask) == 1 and agent.greedy_action([1.5]) == 0
    assert agent.greedy_action([1.5], np.zeros(3, np.int8)) == 0          # all zero: no information
    td = agent.observe([0.5], 1, 1.0, [1.5], False, next_mask=mask)     # bootstrap max over {1, 2}
    assert td == pytest.approx(1.0 + 0.5 * 2.0)
    from camp_mujoco.agents import ObservationError
    with pytest.raises(ObservationError, match="mask"):
        agent.greedy_action([0.5], np.ones(2))


def test_a_pending_novel_state_survives_a_checkpoint():
    q = ValueAwareODAQuantizer(2, K_max=4, novelty_radius=1.0, init_codevector=[0.0, 0.0],
                               split_test=False, pace=False)
    q.bind(2)
    q.observe_td(np.array([5.0, 5.0]), 0, 0, 1.0)  # far: waits for the next update
    copy = ValueAwareODAQuantizer(2, K_max=4, novelty_radius=1.0, init_codevector=[0.0, 0.0],
                                  split_test=False, pace=False)
    copy.bind(2)
    copy.set_state(q.get_state())
    assert copy.update(np.array([0.1, 0.0])) == q.update(np.array([0.1, 0.0]))
    np.testing.assert_array_equal(copy.mu, q.mu)
    assert q.K == 2 or q.K == 3  # the grown codevector is there in both
    assert any(np.allclose(m, [5.0, 5.0]) for m in q.mu)


def _relaxing(**params):
    """A voda quantizer past annealing, with explored-space relaxation on a 10 m x 10 m box."""
    params = {"relax_every": 1, "K_max": 1, **params}
    q = ValueAwareODAQuantizer(2, T_max=1.0, T_min=0.5, split_test=False, pace=False,
                               init_codevector=[5.0, 5.0], **params)
    q.bind(2, [0.0, 0.0], [10.0, 10.0])
    q.update(np.array([5.0, 5.0]))  # initialise (K_max = 2: and duplicate)
    q.done = True
    return q


def test_relaxation_moves_a_codevector_to_the_centroid_of_the_explored_ground_not_of_the_visits():
    q = _relaxing()
    for _ in range(500):  # the robot spends its time at (1, 1) ...
        q.observe_td(np.array([1.1, 1.1]), 0, 0, 0.0)
    for x in ([9.1, 1.1], [1.1, 9.1], [9.1, 9.1]):  # ... and passed once each through three corners
        q.observe_td(np.array(x), 0, 0, 0.0)
    assert q.n_relax == 0
    q.update(np.array([5.0, 5.0]))
    # every visited bin counts once: the centroid of the four corner points, not (1.1, 1.1)-ish
    np.testing.assert_allclose(q.mu[0], [5.1, 5.1])
    assert q.n_relax == 1 and q.K == 1
    np.testing.assert_allclose(q.sigma, q.mu * q.rho[:, None])


def test_relaxation_is_damped_by_relax_step_and_leaves_cells_without_ground_where_they_are():
    q = _relaxing(relax_step=0.5, K_max=2)
    assert q.K == 2
    q.mu = np.array([[2.0, 5.0], [8.0, 5.0]])
    q.rho = np.array([0.5, 0.5])
    q.sigma = q.mu * q.rho[:, None]
    q.observe_td(np.array([1.0, 5.2]), 0, 0, 0.0)  # ground only in the left cell
    q.update(np.array([1.0, 5.2]))
    np.testing.assert_allclose(q.mu, [[1.5, 5.1], [8.0, 5.0]])
    assert not q.frozen  # loop splits do not split a codebook that keeps moving


def test_relaxation_waits_for_relax_every_transitions_and_for_the_end_of_annealing():
    q = _relaxing(relax_every=3)
    q.done = False
    for _ in range(3):
        q.observe_td(np.array([1.0, 1.0]), 0, 0, 0.0)
    q.update(np.array([5.0, 5.0]))
    assert q.n_relax == 0  # annealing not over
    q.done = True
    q.update(np.array([5.0, 5.0]))
    assert q.n_relax == 1 and q._since_relax == 0


def test_batched_ground_equals_one_state_at_a_time():
    X = np.random.default_rng(2).uniform(-1.0, 11.0, size=(300, 2))  # some outside the box: edge bins
    one, many = _relaxing(), _relaxing()
    for x in X:
        one.observe_td(x, 0, 0, 0.0)
    many.observe_td_batch(X, np.zeros(300, np.intp), np.zeros(300, np.intp), np.zeros(300))
    np.testing.assert_array_equal(one._ground.count, many._ground.count)
    np.testing.assert_allclose(one._ground.total, many._ground.total, rtol=1e-12)
    assert one._since_relax == many._since_relax == 300
    assert one._ground.count.sum() == 300 and len(one.ground_points()) == (one._ground.count > 0).sum()


def test_explored_ground_survives_a_checkpoint_and_a_mismatched_one_is_refused():
    q = _relaxing(relax_every=1000)
    q.observe_td(np.array([3.3, 4.4]), 0, 0, 0.0)
    copy = _relaxing(relax_every=1000)
    copy.set_state(q.get_state())
    np.testing.assert_array_equal(copy._ground.count, q._ground.count)
    np.testing.assert_array_equal(copy.ground_points(), [[3.3, 4.4]])
    assert copy._since_relax == 1 and copy.get_params()["relax_every"] == 1000
    coarse = _relaxing(relax_bin=2.0)
    with pytest.raises(AgentConfigError, match="ground_n"):
        coarse.set_state(q.get_state())


@pytest.mark.parametrize("params, field", [
    (dict(relax_every=-1), "relax_every"), (dict(relax_bin=0.0), "relax_bin"),
    (dict(relax_step=1.5), "relax_step"), (dict(relax_every=10, track_step=0.1), "relax_every"),
    (dict(relax_every=10, refine_every=10), "relax_every"),
])
def test_bad_relaxation_settings_name_the_field(params, field):
    with pytest.raises(AgentConfigError, match=field):
        make_quantizer("voda", dim=2, **params)


def test_relaxation_needs_a_bounded_box_of_few_enough_bins():
    with pytest.raises(AgentConfigError, match="relax_every"):
        ValueAwareODAQuantizer(2, relax_every=10).bind(2, None, None)
    with pytest.raises(AgentConfigError, match="relax_bin"):
        ValueAwareODAQuantizer(2, relax_every=10, relax_bin=0.001).bind(2, [0.0, 0.0], [10.0, 10.0])


def test_relax_fill_splits_the_worst_covered_ground_point_off_its_nearest_cell():
    q = _relaxing(K_max=3, relax_fill=True, novelty_radius=6.0)  # no novelty growth below 6 m
    q.mu, q.rho = q.mu[:1], np.ones(1)  # one codevector at (5, 5); the budget leaves room for two
    q.sigma = q.mu * q.rho[:, None]
    for x in ([5.2, 5.2], [6.2, 5.2], [9.7, 5.2]):  # (9.7, 5.2) is 4.7 m away: > radius / 2 = 3 m
        q.observe_td(np.array(x), 0, 0, 0.0)
    events = q.update(np.array([5.0, 5.0]))
    assert events == [Split(0, 1)] and q.K == 2
    # the child starts at the ground point, then the Lloyd step moves both to their cells' centroids
    np.testing.assert_allclose(q.mu, [[5.7, 5.2], [9.7, 5.2]])
    q.observe_td(np.array([5.7, 5.2]), 0, 0, 0.0)
    assert q.update(np.array([5.0, 5.0])) == []  # every ground point within radius / 2 now
    with pytest.raises(AgentConfigError, match="relax_fill"):
        make_quantizer("voda", dim=2, relax_fill=True)


def test_relax_until_ends_the_relaxations_for_good_and_freezes_the_codebook():
    q = _relaxing(relax_every=2, relax_until=4)
    for _ in range(2):
        q.observe_td(np.array([1.0, 1.0]), 0, 0, 0.0)
    q.update(np.array([5.0, 5.0]))
    assert q.n_relax == 1 and q.relaxing and not q.frozen
    for _ in range(2):
        q.observe_td(np.array([9.0, 9.0]), 0, 0, 0.0)
    before = q.mu.copy()
    q.update(np.array([5.0, 5.0]))  # 4 transitions reported: over
    assert q.n_relax == 1 and not q.relaxing and q.frozen
    np.testing.assert_array_equal(q.mu, before)
    with pytest.raises(AgentConfigError, match="relax_until"):
        make_quantizer("voda", dim=2, relax_until=5)


def test_the_shipped_voda_relax_config_is_the_tuned_variant():
    """`voda_relax.toml` holds candidate 31 of benchmarks/results/grid_vs_oda_2000ep/tuning.md
    (``k121rxuf`` in benchmarks/tuning_runs.py): voda with these overrides, at 2000 episodes."""
    from camp_mujoco.experiments.config import load_config

    shipped = load_config("voda_relax")
    tuned = load_config("voda", ["quantizer.params.K_max=121", "quantizer.params.relax_every=1000",
                                 "quantizer.params.relax_until=30000", "quantizer.params.relax_fill=true",
                                 "training.episodes=2000",
                                 # the defaults the candidate ran with, listed in the config
                                 "quantizer.params.relax_bin=0.5", "quantizer.params.relax_step=1.0"])
    assert shipped.quantizer == tuned.quantizer and shipped.agent == tuned.agent
    assert shipped.env == tuned.env and shipped.training == tuned.training
    agent = shipped.make_agent(spaces.Box(0.0, 40.0, shape=(2,)), spaces.Discrete(8))
    q = agent.quantizer
    assert q.relaxing and q.relax_fill and q.relax_until == 30000 and q.K_max == 121
