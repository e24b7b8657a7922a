"""The context quantizer (a base quantizer on the continuous entries, one Q row per value of
a discrete entry such as the serving cell): event expansion, indices, bounds, the agent
with it, checkpoints and the shipped config."""

import numpy as np
import pytest
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st

from camp_mujoco.agents import AgentConfigError, HybridQAgent, apply_events, make_quantizer
from camp_mujoco.agents.errors import ObservationError
from camp_mujoco.agents.quantizers import (ContextQuantizer, Grow, Merge, Prune, Split,
                                           expand_events)

GRID = dict(low=[0.0, 0.0], high=[10.0, 10.0], bins=[5, 5])
# (x, y, serving RSRP, serving cell) as CampNav observes with observe_radio
BOX = spaces.Box(np.array([0, 0, -160, 0], np.float32), np.array([10, 10, -30, 2], np.float32))


@st.composite
def event_lists(draw):
    """A base table of K codevectors, C contexts, and a valid sequence of base events."""
    k0 = k = draw(st.integers(1, 5))
    C = draw(st.integers(1, 4))
    events = []
    for _ in range(draw(st.integers(0, 8))):
        kind = draw(st.sampled_from(["split", "grow", "merge", "prune"] if k > 1
                                    else ["split", "grow"]))
        if kind in ("split", "grow"):
            events.append((Split if kind == "split" else Grow)(draw(st.integers(0, k - 1)), k))
            k += 1
        elif kind == "merge":
            keep = draw(st.integers(0, k - 1))
            removed = draw(st.integers(0, k - 2))
            removed += removed >= keep
            events.append(Merge(keep, removed))
            k -= 1
        else:
            events.append(Prune(draw(st.integers(0, k - 1))))
            k -= 1
    return k0, C, events


@settings(max_examples=200, deadline=None)
@given(event_lists(), st.integers(0, 2**31 - 1))
def test_expanded_events_act_on_every_context_row_as_the_base_events_on_the_codevector(case, seed):
    K0, C, events = case
    rng = np.random.default_rng(seed)
    q3 = rng.normal(size=(K0, C, 3))
    n3 = rng.integers(0, 4, size=(K0, C, 3)).astype(float)
    # reference: the per-row rules act column by column, so the base events on a (K, C * A)
    # table are the C contexts' rows side by side
    q_ref, n_ref = apply_events(q3.reshape(K0, -1), n3.reshape(K0, -1), events)
    q, n = apply_events(q3.reshape(K0 * C, 3), n3.reshape(K0 * C, 3), expand_events(events, C))
    np.testing.assert_array_equal(q.reshape(len(q_ref), -1), q_ref)
    np.testing.assert_array_equal(n.reshape(len(n_ref), -1), n_ref)


def test_merge_with_the_kept_codevector_above_the_removed_one_by_hand():
    # rows (codevector, context): 0:(0,0) 1:(0,1) 2:(1,0) 3:(1,1); fold codevector 0 into 1
    assert expand_events([Merge(1, 0)], 2) == [Merge(3, 1), Merge(1, 0)]
    q, _ = apply_events(np.array([[1.0], [2.0], [3.0], [4.0]]), np.ones((4, 1)),
                        [Merge(3, 1), Merge(1, 0)])
    np.testing.assert_allclose(q, [[2.0], [3.0]])  # (1 + 3) / 2 and (2 + 4) / 2


def test_index_is_base_index_times_contexts_plus_context():
    ctx = ContextQuantizer(4, base="grid", n_contexts=3, context_entry=3, ignore=[2],
                           base_params=GRID)
    grid = make_quantizer("grid", **GRID)
    assert ctx.K == 25 * 3 and ctx.dim == 4
    x = np.array([[1.0, 9.0, -80.0, 0.0], [1.0, 9.0, -60.0, 2.0], [7.3, 2.2, -99.0, 1.0]])
    expected = grid.assign(x[:, :2]) * 3 + x[:, 3].astype(int)
    np.testing.assert_array_equal(ctx.assign(x), expected)
    assert [ctx.assign(row) for row in x] == expected.tolist()
    assert ctx.codevectors.shape == (75, 3)
    np.testing.assert_array_equal(ctx.codevectors[expected[2], :2], grid.codevectors[expected[2] // 3])


@pytest.mark.parametrize("cell", [1.5, -1.0, 3.0])
def test_a_context_that_is_not_an_integer_in_range_is_an_observation_error(cell):
    ctx = ContextQuantizer(4, base="grid", n_contexts=3, context_entry=3, ignore=[2],
                           base_params=GRID)
    with pytest.raises(ObservationError, match="entry 3 must be an integer in"):
        ctx.assign(np.array([1.0, 1.0, -80.0, cell]))
    with pytest.raises(ObservationError, match="entry 3"):
        ctx.assign(np.array([[1.0, 1.0, -80.0, 0.0], [1.0, 1.0, -80.0, cell]]))


def test_auto_context_count_comes_from_the_state_box_and_a_too_small_count_is_refused():
    ctx = ContextQuantizer(4, base="grid", context_entry=3, ignore=[2], base_params=GRID)
    with pytest.raises(AgentConfigError, match="resolved by bind"):
        _ = ctx.K
    ctx.bind(8, BOX.low, BOX.high)
    assert ctx.n_contexts == 3 and ctx.K == 75
    small = ContextQuantizer(4, base="grid", n_contexts=2, context_entry=3, ignore=[2],
                             base_params=GRID)
    with pytest.raises(AgentConfigError, match="reaches 2"):
        small.bind(8, BOX.low, BOX.high)


@pytest.mark.parametrize("kwargs, match", [
    (dict(base="context"), "unknown base"),
    (dict(base="nope"), "unknown base"),
    (dict(context_entry=4), "context_entry"),
    (dict(ignore=[3]), "not a continuous entry"),
    (dict(ignore=[0, 1, 2]), "no continuous entry"),
    (dict(base_params=dict(GRID, seed=1)), "seed"),
    (dict(base_params=dict(low=[0.0], high=[1.0], bins=[2])), "dimension"),
    (dict(n_contexts=0), "n_contexts"),
    (dict(base_params=[1, 2]), "must be a table"),
])
def test_bad_parameters_are_config_errors(kwargs, match):
    params = dict(base="grid", n_contexts=3, context_entry=3, ignore=[2], base_params=GRID)
    params.update(kwargs)
    with pytest.raises(AgentConfigError, match=match):
        ContextQuantizer(4, **params)


def _agent(base="voda", seed=0):
    base_params = (GRID if base == "grid" else
                   dict(K_max=12, T_max=20.0, T_min=0.5, perturb=1.0, merge_threshold=0.1,
                        conv_tol=1e-12, max_level_steps=50, split_test=False, pace=False,
                        novelty_radius="auto", anneal_K_max=4))
    quantizer = make_quantizer("context", dim=4, base=base, context_entry=3, ignore=[2],
                               base_params=base_params)
    return HybridQAgent(BOX, spaces.Discrete(8), quantizer, alpha=0.5, epsilon=0.3,
                        vq_every=1, seed=seed)


def test_the_same_position_with_another_serving_cell_learns_another_row():
    agent = _agent("grid")
    x_a = np.array([5.0, 5.0, -80.0, 0.0])
    x_b = np.array([5.0, 5.0, -80.0, 2.0])
    agent.observe(x_a, 3, -10.0, x_a, terminated=True)
    k_a, k_b = agent.quantizer.assign(x_a), agent.quantizer.assign(x_b)
    assert k_a != k_b and k_a // 3 == k_b // 3
    assert agent.q_table[k_a, 3] == -5.0 and not agent.q_table[k_b].any()


def test_voda_base_grows_rows_for_every_context_and_round_trips(tmp_path):
    agent = _agent("voda", seed=4)
    rng = np.random.default_rng(0)
    for _ in range(600):
        x = np.array([*rng.uniform(0, 10, 2), -80.0, float(rng.integers(3))])
        x2 = np.clip(x + np.array([*rng.normal(0, 1.0, 2), 0.0, 0.0]), BOX.low, BOX.high)
        a = agent.act(x)
        agent.observe(x, a, float(rng.normal()), x2, terminated=bool(rng.random() < 0.05))
    quantizer = agent.quantizer
    assert quantizer.base.K > 1 and quantizer.K == 3 * quantizer.base.K
    assert agent.q_table.shape == (quantizer.K, 8)
    path = agent.save(tmp_path / "agent.npz")
    loaded = HybridQAgent.load(path)
    assert loaded.quantizer.get_params() == quantizer.get_params()
    np.testing.assert_array_equal(loaded.q_table, agent.q_table)
    np.testing.assert_array_equal(loaded.quantizer.base.mu, quantizer.base.mu)
    probes = np.column_stack([rng.uniform(0, 10, (50, 2)), np.full(50, -80.0),
                              rng.integers(0, 3, 50)])
    assert [loaded.greedy_action(p) for p in probes] == [agent.greedy_action(p) for p in probes]
    # continuing the loaded agent equals continuing the original
    x = probes[0]
    assert loaded.act(x) == agent.act(x)


def test_the_shipped_voda_cell_config_builds_a_context_agent():
    from camp_mujoco.experiments.config import load_config

    cfg = load_config("voda_cell")
    assert cfg.quantizer.name == "context"
    assert cfg.quantizer.params["base"] == "voda" and cfg.quantizer.params["dim"] == 4
    assert cfg.quantizer.params["base_params"]["K_max"] <= 150
    assert cfg.env.kwargs["observe_radio"] is True
