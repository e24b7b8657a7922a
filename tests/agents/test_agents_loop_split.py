"""Loop splits (voda mechanism 4, ``HybridQAgent(loop_split=True)``) and greedy probes
(``greedy_every``; at the end of this file): a persistent greedy
cycle gives its states cells of their own; exploring decisions, transient cycles, an
annealing codebook and a spent budget do not."""

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import AgentConfigError, HybridQAgent, ObservationError, make_quantizer
from camp_mujoco.agents.quantizers import Split

BOX = spaces.Box(0.0, 10.0, shape=(2,), dtype=np.float64)
EAST, WEST = 0, 1


def _frozen(codevectors, **params):
    """A voda quantizer whose annealing is over, with the given codevectors (K, 2)."""
    q = make_quantizer("voda", dim=2, K_max=params.pop("K_max", 8), split_test=False, pace=False,
                       init_codevector=codevectors[0], **params)
    q.bind(2)
    q.mu = np.array(codevectors, dtype=float)
    q.rho = np.full(len(codevectors), 1.0 / len(codevectors))
    q.sigma = q.mu * q.rho[:, None]
    q._follow([])  # statistics sized by bind for one codevector; resize them
    for name in q._STATS:
        arr = getattr(q, name)
        setattr(q, name, np.zeros((len(codevectors),) + arr.shape[1:]))
    q.done = True
    return q


def _cycling_agent(**kw):
    # two cells split at x = 5: the left one says east, the right one says west, so a robot
    # at the boundary bounces between x = 4.5 and x = 5.5 for ever
    q = _frozen([[2.0, 5.0], [8.0, 5.0]], loop_reserve=kw.pop("loop_reserve", 4))
    agent = HybridQAgent(BOX, spaces.Discrete(2), q, epsilon=0.0, epsilon_min=0.0, vq_every=0,
                         alpha=1e-9, loop_split=True, **kw)
    agent.q_table[:] = [[10.0, 0.0], [0.0, 10.0]]
    return agent, q


def _bounce(agent, decisions, explore=True):
    x = np.array([4.5, 5.0])
    for _ in range(decisions):
        a = agent.act(x, explore=explore)
        x2 = x + (np.array([1.0, 0.0]) if a == EAST else np.array([-1.0, 0.0]))
        agent.observe(x, a, -1.0, x2, False)
        x = x2


def test_a_persistent_greedy_cycle_gives_its_states_their_own_cells():
    agent, q = _cycling_agent(loop_patience=6)
    q_before = agent.q_table.copy()
    _bounce(agent, 7)  # 6 decisions close the cycle 6 times from the 2nd decision on
    assert q.K == 4 and q.n_loop_splits == 2
    np.testing.assert_allclose(np.sort(q.mu[2:, 0]), [4.5, 5.5])
    # each new cell is a Split child of the cell its state was in: a copy of that Q row
    for child in (2, 3):
        parent = 0 if q.mu[child, 0] < 5.0 else 1
        np.testing.assert_allclose(agent.q_table[child], q_before[parent], atol=1e-6)


def test_a_short_cycle_does_not_split():
    agent, q = _cycling_agent(loop_patience=20)
    _bounce(agent, 15)
    assert q.K == 2


def test_exploring_decisions_never_count():
    agent, q = _cycling_agent(loop_patience=2)
    agent.epsilon = 1.0  # every decision explores; force the same bouncing moves
    x = np.array([4.5, 5.0])
    for i in range(20):
        agent.act(x, explore=True)
        a = EAST if i % 2 == 0 else WEST
        x2 = x + (1.0 if a == EAST else -1.0) * np.array([1.0, 0.0])
        agent.observe(x, a, -1.0, x2, False)
        x = x2
    assert q.K == 2


def test_the_loop_budget_and_the_min_separation_hold():
    agent, q = _cycling_agent(loop_patience=2, loop_reserve=1)
    _bounce(agent, 40)
    assert q.n_loop_splits == 1 and q.K == 3  # the reserve is spent after one state
    # a state closer than loop_min_sep to a codevector gets none
    q2 = _frozen([[2.0, 5.0], [8.0, 5.0]], loop_reserve=5, loop_min_sep=1.0)
    assert q2.split_at(np.array([[2.5, 5.0], [5.0, 5.0]])) == [Split(0, 2)]
    np.testing.assert_allclose(q2.mu[2], [5.0, 5.0])


def test_an_annealing_codebook_is_never_split():
    q = _frozen([[2.0, 5.0], [8.0, 5.0]], loop_reserve=5)
    q.done = False
    assert q.split_at(np.array([[5.0, 5.0]])) == [] and q.K == 2


def test_growth_leaves_the_reserve_free():
    q = make_quantizer("voda", dim=2, K_max=150, loop_reserve=30, novelty_radius="auto")
    q.bind(8, [0.0, 0.0], [40.0, 40.0])
    assert 120 * 1.5 * np.sqrt(3) * q._radius ** 2 == pytest.approx(1600.0)
    assert q._growth_budget() == 120


@pytest.mark.parametrize("kw, field", [(dict(loop_window=1), "loop_window"),
                                       (dict(loop_tol=-0.1), "loop_tol"),
                                       (dict(loop_patience=0), "loop_patience"),
                                       (dict(loop_split="yes"), "loop_split")])
def test_bad_loop_arguments_name_the_field(kw, field):
    q = make_quantizer("voda", dim=2)
    with pytest.raises(AgentConfigError, match=field):
        HybridQAgent(BOX, spaces.Discrete(2), q, **kw)


def test_loop_split_needs_a_quantizer_that_splits_at_states():
    with pytest.raises(AgentConfigError, match="loop_split"):
        HybridQAgent(BOX, spaces.Discrete(2), make_quantizer("grid", low=[0, 0], high=[10, 10], bins=[2, 2]), loop_split=True)
    with pytest.raises(AgentConfigError, match="loop_reserve"):
        make_quantizer("voda", dim=2, K_max=8, loop_reserve=8)


def _bounce_batch(agent, decisions, cycling=(True, False), x=None):
    """Robots side by side on the batched path, from ``x`` (N, 2) or the cell boundary:
    robot i bounces across it when ``cycling[i]``, else walks north (no cycle); returns
    the last states."""
    if x is None:
        x = np.array([[4.5, 1.0 + 2.0 * i] for i in range(len(cycling))])
    for _ in range(decisions):
        a = agent.act_batch(x, explore=True)
        step = np.where(a == EAST, 1.0, -1.0)[:, None] * np.array([[1.0, 0.0]])
        x2 = np.where(np.array(cycling)[:, None], x + step, x + np.array([[0.0, 0.6]]))
        agent.learn_batch(x, a, np.full(len(x), -1.0), x2, np.zeros(len(x), dtype=bool),
                          robot=np.arange(len(x)))
        x = x2
    return x


def test_the_batched_path_splits_a_robots_persistent_cycle_as_per_sample():
    one, q_one = _cycling_agent(loop_patience=6)
    _bounce(one, 7)
    batched, q_batched = _cycling_agent(loop_patience=6)
    batched.check_batchable()  # loop splits have a batched path
    _bounce_batch(batched, 7)
    assert q_batched.K == q_one.K == 4 and q_batched.n_loop_splits == 2
    np.testing.assert_allclose(np.sort(q_batched.mu[2:, 0]), np.sort(q_one.mu[2:, 0]))


def test_batched_loop_histories_are_per_robot_and_end_with_the_episode():
    # two robots that each bounce: their histories do not mix (each closes its own cycle)
    agent, q = _cycling_agent(loop_patience=6, loop_reserve=4)
    x = _bounce_batch(agent, 5, cycling=(True, True))  # 4 closures each
    assert q.K == 2 and set(agent._robot_loops) == {0, 1}
    agent.end_episode(robot=0)  # robot 0's episode ended: its history is gone
    assert set(agent._robot_loops) == {1}
    _bounce_batch(agent, 2, cycling=(False, True), x=x)  # robot 1 reaches 6; 0 walks off
    assert q.n_loop_splits == 2
    with pytest.raises(ObservationError, match="robot="):
        agent.learn_batch(np.zeros((1, 2)), [0], [0.0], np.zeros((1, 2)), [False])


def test_batched_loop_histories_survive_a_checkpoint(tmp_path):
    agent, q = _cycling_agent(loop_patience=6)
    x = _bounce_batch(agent, 4)  # mid-cycle: 3 closures so far
    loaded = HybridQAgent.load(agent.save(tmp_path / "a.npz"))
    assert {r: (len(h.states), h.run) for r, h in loaded._robot_loops.items()} == \
        {r: (len(h.states), h.run) for r, h in agent._robot_loops.items()}
    assert agent._robot_loops[0].run == (2, 3)
    for a in (agent, loaded):
        _bounce_batch(a, 3, x=x)
    assert loaded.quantizer.n_loop_splits == agent.quantizer.n_loop_splits == 2
    np.testing.assert_array_equal(loaded.quantizer.mu, agent.quantizer.mu)


def test_loop_state_survives_save_and_load(tmp_path):
    agent, q = _cycling_agent(loop_patience=6)
    _bounce(agent, 7)
    agent.end_episode()
    loaded = HybridQAgent.load(agent.save(tmp_path / "a.npz"))
    assert loaded.quantizer.n_loop_splits == 2 and loaded.loop_split and loaded.loop_patience == 6
    np.testing.assert_array_equal(loaded.q_table, agent.q_table)


# ------------------------------------------------------------------ greedy probes
# (``greedy_every = g``: every g-th training episode at epsilon 0, in the per-sample and the
# batched schedule alike; with loop splits, a cycle exploration would break persists in a probe)


def _agent(**kw):
    return HybridQAgent(BOX, spaces.Discrete(4), make_quantizer("grid", bins=4, low=[0, 0],
                                                                high=[10, 10]),
                        epsilon=1.0, epsilon_decay=0.9, epsilon_min=0.05, **kw)


def test_every_gth_episode_is_greedy_and_the_others_follow_the_schedule():
    agent = _agent(greedy_every=3)
    plain = _agent()
    seen = [agent.epsilon]
    for _ in range(9):
        agent.end_episode()
        plain.end_episode()
        seen.append(agent.epsilon)
    expected = [0.0 if e % 3 == 2 else max(0.05, 0.9 ** e) for e in range(10)]
    assert seen == expected
    # the batched path's schedule is the same function of the episode index
    eps, _ = agent.schedules(np.arange(10))
    assert eps.tolist() == expected
    assert plain.schedules(np.arange(10))[0].tolist() == [max(0.05, 0.9 ** e) for e in range(10)]


def test_a_probe_episode_acts_greedily_even_when_exploring():
    agent = _agent(greedy_every=2)
    agent.q_table[:, 3] = 1.0
    agent.end_episode()  # episode index 1: a probe
    assert agent.epsilon == 0.0
    x = np.array([3.0, 4.0])
    assert {agent.act(x) for _ in range(200)} == {3}
    agent.end_episode()  # index 2: exploring again at the decayed epsilon
    assert agent.epsilon == pytest.approx(0.81)
    assert len({agent.act(x) for _ in range(200)}) > 1


def test_probes_let_the_loop_detector_see_a_cycle_that_exploration_keeps_breaking():
    def agent(greedy_every):
        q = _frozen([[2.0, 5.0], [8.0, 5.0]], loop_reserve=4)
        a = HybridQAgent(BOX, spaces.Discrete(2), q, epsilon=0.5, epsilon_decay=1.0,
                         epsilon_min=0.5, vq_every=0, alpha=1e-9, loop_split=True,
                         loop_patience=10, greedy_every=greedy_every, seed=3)
        a.q_table[:] = [[10.0, 0.0], [0.0, 10.0]]
        return a, q

    explorer, q_explorer = agent(0)
    prober, q_prober = agent(2)
    for a in (explorer, prober):
        for _ in range(2):  # two episodes of 12 decisions at the cell boundary
            _bounce(a, 12)
            a.end_episode()
    assert q_explorer.n_loop_splits == 0  # at epsilon 0.5, 10 greedy closures in a row are rare
    assert q_prober.n_loop_splits == 2 and q_prober.K == 4  # the probe (episode 1) split it


@pytest.mark.parametrize("value, message", [
    (1, r"greedy_every must be 0 \(no greedy probes\) or >= 2"),
    (-2, "greedy_every"),
    (2.5, "greedy_every"),
])
def test_bad_greedy_every(value, message):
    with pytest.raises(AgentConfigError, match=message):
        _agent(greedy_every=value)


def test_save_and_load_keep_the_probe_schedule(tmp_path):
    agent = _agent(greedy_every=4)
    for _ in range(3):
        agent.end_episode()
    assert agent.epsilon == 0.0
    path = agent.save(tmp_path / "agent.npz")
    back = HybridQAgent.load(path)
    assert back.greedy_every == 4 and back.epsilon == 0.0
    back.end_episode()
    agent.end_episode()
    assert back.epsilon == agent.epsilon > 0.0


# ------------------------------------------------------------------ n-step targets
def _chain_agent(**kw):
    quantizer = make_quantizer("grid", bins=[5, 1], low=[0, 0], high=[5, 1])
    return HybridQAgent(spaces.Box(0.0, np.array([5.0, 1.0]), dtype=np.float64), spaces.Discrete(2),
                        quantizer, gamma=0.5, alpha=1.0, alpha_decay=1.0, vq_every=0, **kw)


def _cell(i):
    return np.array([i + 0.5, 0.5])


def test_n_step_targets_by_hand():
    agent = _chain_agent(n_step=3)
    assert agent.observe(_cell(0), 0, 1.0, _cell(1), False) == 0.0  # waiting for 3
    agent.observe(_cell(1), 0, 2.0, _cell(2), False)
    assert agent.q_table[:, 0].tolist() == [0.0] * 5
    agent.q_table[3] = [8.0, 0.0]  # the bootstrap of the first target
    agent.observe(_cell(2), 0, 3.0, _cell(3), False)  # 1 + 0.5 * 2 + 0.25 * 3 + 0.125 * 8
    assert agent.q_table[0, 0] == pytest.approx(3.75)
    agent.observe(_cell(3), 0, 4.0, _cell(4), True)  # terminal: the rest get exact returns
    assert agent.q_table[1, 0] == pytest.approx(2 + 0.5 * 3 + 0.25 * 4)
    assert agent.q_table[2, 0] == pytest.approx(3 + 0.5 * 4)
    assert agent.q_table[3, 0] == pytest.approx(4.0)
    assert agent.visit_counts[:4, 0].tolist() == [1.0] * 4


def test_n_step_truncation_bootstraps_at_the_end_of_the_episode():
    agent = _chain_agent(n_step=4)
    agent.q_table[2] = [0.0, 6.0]
    agent.observe(_cell(0), 1, 1.0, _cell(1), False)
    agent.observe(_cell(1), 1, 1.0, _cell(2), False)  # truncated here: two pending
    assert agent.q_table[0, 1] == 0.0
    agent.end_episode()
    assert agent.q_table[0, 1] == pytest.approx(1 + 0.5 * 1 + 0.25 * 6)
    assert agent.q_table[1, 1] == pytest.approx(1 + 0.5 * 6)
    # nothing pending leaks into the next episode
    agent.observe(_cell(4), 0, 5.0, _cell(3), True)
    assert agent.q_table[4, 0] == pytest.approx(5.0)


def test_one_step_is_the_default_and_n_step_round_trips(tmp_path):
    one, default = _chain_agent(n_step=1), _chain_agent()
    for agent in (one, default):
        agent.observe(_cell(0), 0, 1.0, _cell(1), False)
    assert one.q_table.tolist() == default.q_table.tolist() and one.q_table[0, 0] == 1.0
    agent = _chain_agent(n_step=5, n_step_cut=False)
    back = HybridQAgent.load(agent.save(tmp_path / "agent.npz"))
    assert back.n_step == 5 and back.n_step_cut is False
    assert _chain_agent().n_step_cut is True


@pytest.mark.parametrize("cut, expected", [(True, 1 + 0.5 * 5.0),
                                           (False, 1 + 0.5 * 2 + 0.25 * 3)])
def test_n_step_return_is_cut_at_a_non_greedy_action(cut, expected):
    """Watkins's cut: the second action is not the greedy one of its cell (Q row [0, 5]),
    so the first state's 3-step target stops there and bootstraps on max Q of that cell;
    without the cut it carries the exploring step's rewards."""
    agent = _chain_agent(n_step=3, n_step_cut=cut)
    agent.q_table[1] = [0.0, 5.0]
    agent.observe(_cell(0), 0, 1.0, _cell(1), False)
    agent.observe(_cell(1), 0, 2.0, _cell(2), False)  # action 0 at cell 1: exploring
    agent.observe(_cell(2), 0, 3.0, _cell(3), False)  # the first target is due
    assert agent.q_table[0, 0] == pytest.approx(expected)


def test_n_step_cut_reads_greediness_over_the_allowed_actions():
    """With a mask, an action is greedy when it is the best allowed one: action 0 at cell 1
    (Q row [0, 5], heading 1 masked) is greedy, so nothing is cut."""
    agent = _chain_agent(n_step=3)
    agent.q_table[1] = [0.0, 5.0]
    only_0 = np.array([1, 0], dtype=np.int8)
    agent.observe(_cell(0), 0, 1.0, _cell(1), False, next_mask=only_0)
    agent.observe(_cell(1), 0, 2.0, _cell(2), False)
    agent.observe(_cell(2), 0, 3.0, _cell(3), False)
    assert agent.q_table[0, 0] == pytest.approx(1 + 0.5 * 2 + 0.25 * 3)


@pytest.mark.parametrize("kwargs, message", [
    ({"n_step": 0}, "n_step"),
    ({"n_step": 3, "n_step_cut": "yes"}, "n_step_cut must be a bool"),
    ({"n_step": 3, "hold_action": True}, "does not combine with hold_action"),
    ({"n_step": 3, "replay_capacity": 10, "replay_batch": 2}, "does not combine"),
])
def test_bad_n_step(kwargs, message):
    with pytest.raises(AgentConfigError, match=message):
        _chain_agent(**kwargs)


def test_n_step_has_no_batched_path():
    with pytest.raises(AgentConfigError, match="n_step > 1"):
        _chain_agent(n_step=2).check_batchable()


# ------------------------------------------------------------------ conflict splits
# (``conflict_split``: two cells whose greedy actions lead into each other get a codevector
# at each side's mean crossing state, whether or not a greedy cycle was ever run)


def _conflicting_agent(**kw):
    q = _frozen([[2.0, 5.0], [8.0, 5.0]], loop_reserve=4)
    agent = HybridQAgent(BOX, spaces.Discrete(2), q, epsilon=0.0, epsilon_min=0.0, vq_every=0,
                         alpha=1e-9, conflict_split=True, conflict_every=1, **kw)
    agent.q_table[:] = [[10.0, 0.0], [0.0, 10.0]]  # left says east, right says west
    return agent, q


def test_a_greedy_conflict_splits_at_the_mean_crossing_states():
    agent, q = _conflicting_agent(conflict_min=3)
    for x0 in (4.4, 4.5, 4.6):  # three crossings each way, in separate short episodes
        agent.observe([x0, 5.0], EAST, -1.0, [x0 + 1.0, 5.0], False)
        agent.observe([x0 + 1.0, 5.0], WEST, -1.0, [x0, 5.0], False)
        assert q.K == 2
    agent.end_episode()
    assert q.K == 4 and q.n_loop_splits == 2
    np.testing.assert_allclose(np.sort(q.mu[2:, 0]), [4.5, 5.5])
    assert agent._crossings is None  # counts restart on the new partition


def test_no_conflict_without_enough_crossings_or_when_one_side_leads_elsewhere(tmp_path):
    agent, q = _conflicting_agent(conflict_min=4)
    for x0 in (4.4, 4.5, 4.6):
        agent.observe([x0, 5.0], EAST, -1.0, [x0 + 1.0, 5.0], False)
        agent.observe([x0 + 1.0, 5.0], WEST, -1.0, [x0, 5.0], False)
    agent.end_episode()
    assert q.K == 2  # 3 < conflict_min crossings
    loaded = HybridQAgent.load(agent.save(tmp_path / "a.npz"))  # the counts are kept
    np.testing.assert_array_equal(loaded._crossings[0], agent._crossings[0])
    np.testing.assert_array_equal(loaded._crossings[1], agent._crossings[1])
    agent.q_table[1] = [10.0, 0.0]  # the right cell now says east: no conflict
    agent.observe([4.5, 5.0], EAST, -1.0, [5.5, 5.0], False)
    agent.end_episode()
    assert q.K == 2


def test_conflict_split_needs_a_splitting_quantizer_and_one_step_targets():
    grid = make_quantizer("grid", low=[0, 0], high=[10, 10], bins=[2, 2])
    with pytest.raises(AgentConfigError, match="conflict_split needs"):
        HybridQAgent(BOX, spaces.Discrete(2), grid, conflict_split=True)
    q = _frozen([[2.0, 5.0], [8.0, 5.0]], loop_reserve=4)
    with pytest.raises(AgentConfigError, match="n_step"):
        HybridQAgent(BOX, spaces.Discrete(2), q, conflict_split=True, n_step=3)
    with pytest.raises(AgentConfigError, match="conflict_split"):
        _conflicting_agent()[0].check_batchable()


def test_the_shipped_voda_conflict_config_is_the_tuned_variant():
    """`voda_conflict.toml` holds the settings tuned in benchmarks/results/grid_vs_oda_2000ep/
    tuning.md (session 9): voda with these overrides, and builds a conflict-splitting agent."""
    from camp_mujoco.experiments.config import load_config

    shipped = load_config("voda_conflict")
    tuned = load_config("voda", ["quantizer.params.K_max=141", "quantizer.params.loop_reserve=20",
                                 "agent.conflict_split=true", "agent.conflict_every=10",
                                 "agent.conflict_min=20", "agent.conflict_start=500"])
    assert shipped.quantizer == tuned.quantizer and shipped.agent == tuned.agent
    assert shipped.env == tuned.env
    agent = shipped.make_agent(BOX, spaces.Discrete(8))
    assert agent.conflict_split and agent.quantizer.loop_reserve == 20


def _wander(agent, decisions, rng, radius):
    """Greedy-looking decisions whose states wander at random within ``radius`` of (5, 5):
    a cycle that never returns to the same state."""
    x = np.array([4.5, 5.0])
    for _ in range(decisions):
        agent._greedy_choice = True  # as if act had chosen greedily
        x2 = np.array([5.0, 5.0]) + rng.uniform(-radius, radius, size=2) / np.sqrt(2.0)
        agent.observe(x, EAST, -1.0, x2, False)
        x = x2


def test_the_dwell_test_catches_a_cycle_that_never_returns_exactly():
    rng = np.random.default_rng(0)
    agent, q = _cycling_agent(loop_patience=6, loop_tol=0.25, loop_window=4)
    _wander(agent, 30, rng, radius=0.9)  # the return test with tol 0.25 m rarely closes it
    assert q.K == 2
    agent, q = _cycling_agent(loop_patience=6, loop_tol=1.0, loop_detect="dwell",
                              loop_reserve=3)
    _wander(agent, 6, np.random.default_rng(0), radius=0.9)
    assert q.K == 2 + 3 and q.n_loop_splits == 3  # the reserve caps the split states
    assert np.linalg.norm(q.mu[2:] - [5.0, 5.0], axis=1).max() <= 0.9


def test_the_dwell_test_ignores_progress_and_explored_decisions():
    agent, q = _cycling_agent(loop_patience=4, loop_tol=1.0, loop_detect="dwell")
    x = np.array([0.5, 5.0])
    for _ in range(9):  # one step east a decision: four states span 3 m, 1.5 m from their mean
        agent._greedy_choice = True
        agent.observe(x, EAST, -1.0, x + [1.0, 0.0], False)
        x = x + [1.0, 0.0]
    assert q.K == 2
    _bounce(agent, 12)  # the exact bounce dwells as well
    assert q.K > 2
    agent, q = _cycling_agent(loop_patience=4, loop_tol=1.0, loop_detect="dwell")
    agent.epsilon = 1.0  # every decision explores: no history
    _bounce(agent, 12)
    assert q.K == 2
    with pytest.raises(AgentConfigError, match="loop_detect"):
        _cycling_agent(loop_detect="cells")


def test_no_cycle_counts_before_loop_start():
    agent, q = _cycling_agent(loop_patience=4, loop_tol=1.0, loop_detect="dwell", loop_start=2)
    _bounce(agent, 12)
    agent.end_episode()
    _bounce(agent, 12)
    assert q.K == 2  # episodes 0 and 1
    agent.end_episode()
    _bounce(agent, 12)
    assert q.K > 2
    with pytest.raises(AgentConfigError, match="loop_start"):
        _cycling_agent(loop_start=-1)
