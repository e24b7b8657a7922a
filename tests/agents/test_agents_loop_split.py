"""Loop splits (voda mechanism 4, ``HybridQAgent(loop_split=True)``): a persistent greedy
cycle gives its states cells of their own; exploring decisions, transient cycles, an
annealing codebook and a spent budget do not."""

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import AgentConfigError, HybridQAgent, make_quantizer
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


def test_the_batched_path_refuses_loop_splits():
    agent, _ = _cycling_agent()
    with pytest.raises(AgentConfigError, match="loop_split"):
        agent.check_batchable()


def test_loop_state_survives_save_and_load(tmp_path):
    agent, q = _cycling_agent(loop_patience=6)
    _bounce(agent, 7)
    agent.end_episode()
    loaded = HybridQAgent.load(agent.save(tmp_path / "a.npz"))
    assert loaded.quantizer.n_loop_splits == 2 and loaded.loop_split and loaded.loop_patience == 6
    np.testing.assert_array_equal(loaded.q_table, agent.q_table)
