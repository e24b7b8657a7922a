"""Mini-batch quantizer updates (``update_batch``) against the per-sample ``update``.

Peer check on the five Gaussian islands of ``test_agents_oda``: the batched ODA reaches the
same fixed point as the per-sample one (K = 5, one codevector per island mean) with a hard
distortion within 2 % of it, at every batch size; B = 1 is the per-sample update number for
number. SVQ / SOM likewise (B = 1 equal, a large batch converges to the cell means). voda's
batched TD statistics equal the per-sample ones; its novelty growth is per state.
"""

import numpy as np
import pytest

from camp_mujoco.agents import (AgentConfigError, ODAQuantizer, SOMQuantizer, SVQQuantizer,
                                ValueAwareODAQuantizer)
from camp_mujoco.agents.quantizers import Grow, Split

MEANS = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0], [4.0, 4.0], [2.0, 2.0]])


def _islands(seed=0, n=1500, std=0.3):
    rng = np.random.default_rng(seed)
    x = np.concatenate([m + std * rng.standard_normal((n, 2)) for m in MEANS])
    return x[rng.permutation(len(x))]


def _distortion(x, mu):
    return float(((x[:, None, :] - mu[None]) ** 2).sum(-1).min(axis=1).mean())


def _oda(**kw):
    params = dict(K_max=32, T_max=9.0, T_min=0.25, conv_tol=1e-3, seed=1)
    params.update(kw)
    return ODAQuantizer(2, **params)


def _anneal_batched(q, x, B, cap=400_000):
    n, events = 0, []
    while not q.done and n < cap:
        events += q.update_batch(x[np.arange(n, n + B) % len(x)])
        n += B
    return events


def test_oda_batch_of_one_is_the_per_sample_update():
    x = _islands()
    a, b = _oda(), _oda()
    n = 0
    while not a.done:
        row = x[n % len(x)]
        assert a.update(row) == b.update_batch(row[None, :])
        n += 1
    assert b.done and a.K == b.K == 5
    np.testing.assert_array_equal(a.mu, b.mu)
    np.testing.assert_array_equal(a.rho, b.rho)
    assert (a.n_samples, a.level, a.bb, a.history) == (b.n_samples, b.level, b.bb, b.history)


@pytest.mark.parametrize("B", [8, 64, 512])
def test_oda_batches_reach_the_per_sample_fixed_point_on_the_islands(B):
    x = _islands()
    ref = _oda()
    n = 0
    while not ref.done:
        ref.update(x[n % len(x)])
        n += 1
    q = _oda()
    events = _anneal_batched(q, x, B)
    assert q.done and q.K == ref.K == 5
    assert any(isinstance(e, Split) for e in events)
    d = np.sqrt(((MEANS[:, None, :] - q.mu[None]) ** 2).sum(-1))
    assert np.all(d.min(axis=1) < 0.1)                        # one codevector per island mean
    assert sorted(d.argmin(axis=1).tolist()) == [0, 1, 2, 3, 4]
    np.testing.assert_allclose(q.rho.sum(), 1.0, atol=1e-9)
    # the stated tolerance: hard distortion within 2 % of the per-sample update's
    assert abs(_distortion(x, q.mu) - _distortion(x, ref.mu)) <= 0.02 * _distortion(x, ref.mu)
    assert q.level == ref.level                               # the same temperature ladder


def test_oda_update_batch_is_deterministic_and_keeps_K_at_most_K_max():
    x = _islands(seed=5, n=400)
    runs = []
    for _ in range(2):
        q = _oda(K_max=3, T_min=1e-3, seed=4)
        k = q.K
        for i in range(0, 6000, 50):
            for ev in q.update_batch(x[np.arange(i, i + 50) % len(x)]):
                k += 1 if isinstance(ev, Split) else -1
            assert q.K == k <= 3
        runs.append(q.get_state())
    for key in runs[0]:
        np.testing.assert_array_equal(runs[0][key], runs[1][key])


def test_oda_update_batch_names_the_alternative_for_the_sequential_form():
    q = _oda(update_mode="sequential")
    with pytest.raises(AgentConfigError, match="update"):
        q.update_batch(_islands()[:10])


def test_oda_update_batch_tracks_after_annealing_only_with_track_step():
    x = _islands()
    frozen, tracking = _oda(), _oda(track_step=0.05)
    for q in (frozen, tracking):
        _anneal_batched(q, x, 64)
    mu0 = frozen.mu.copy()
    assert frozen.update_batch(x[:64] + 1.0) == [] and np.array_equal(frozen.mu, mu0)
    before = tracking.mu.copy()
    tracking.update_batch(x[:256] + 1.0)
    shift = (tracking.mu - before).mean(axis=0)
    assert tracking.K == 5 and np.all(shift > 0.05)            # it follows the shifted data


def test_svq_and_som_batch_of_one_is_the_per_sample_update():
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 1.0, (400, 2))
    for make in (lambda: SVQQuantizer(2, init="uniform", low=0.0, high=1.0, n_codevectors=9, seed=2),
                 lambda: SOMQuantizer(2, lattice=[3, 3], init="grid", low=[0, 0], high=[1, 1],
                                      sigma0=1.5, sigma_decay=0.99)):
        a, b = make(), make()
        for row in x:
            a.update(row)
            b.update_batch(row[None, :])
        np.testing.assert_allclose(a.mu, b.mu, rtol=0, atol=1e-12)
        assert a.n_updates == b.n_updates
        a.update(x[:5], step_size=0.1)
        b.update_batch(x[:1], step_size=0.1)
        assert not np.allclose(a.mu, b.mu)  # a batch is one step, not five


@pytest.mark.parametrize("B", [1, 32, 512])
def test_svq_batches_converge_to_the_cell_means(B):
    x = _islands(std=0.3)
    q = SVQQuantizer(2, init="array", codevectors=MEANS + 0.5, step_size=0.05, step_decay=1.0)
    for i in range(0, 20_000, B):
        q.update_batch(x[np.arange(i, i + B) % len(x)], step_size=0.05 / (1.0 + i / 200))
    k = q.assign(x)
    centroids = np.array([x[k == j].mean(axis=0) for j in range(q.K)])
    np.testing.assert_allclose(q.mu, centroids, atol=0.05)


def test_som_batch_moves_neighbours_and_stays_in_the_data_hull():
    rng = np.random.default_rng(1)
    x = rng.uniform(0.0, 1.0, (2000, 2))
    q = SOMQuantizer(2, lattice=[4, 4], init="grid", low=[0, 0], high=[1, 1], sigma0=1.0,
                     sigma_decay=1.0)
    mu0 = q.mu.copy()
    q.update_batch(np.array([[0.0, 0.0]] * 64), step_size=0.5)
    moved = np.linalg.norm(q.mu - mu0, axis=1) > 1e-9
    assert moved.sum() > 1                       # the winner's lattice neighbours moved too
    for i in range(0, 2000, 250):
        q.update_batch(x[i:i + 250], step_size=0.9)
    assert np.all((q.mu >= 0.0) & (q.mu <= 1.0))  # a convex step never leaves the hull


def _voda(**kw):
    params = dict(K_max=40, T_max=100.0, T_min=0.5, perturb=1.0, conv_tol=1e-12,
                  max_level_steps=300, split_test=True, split_min_samples=5, split_min_f=1.0,
                  split_min_diff=0.1, pace=True, pace_block=37, min_level_steps=50, seed=3)
    params.update(kw)
    q = ValueAwareODAQuantizer(2, **params)
    q.bind(4)
    return q


def test_voda_batched_td_statistics_equal_the_per_sample_ones():
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 40.0, (600, 2))
    acts = rng.integers(0, 4, 600)
    td = rng.normal(0.0, 3.0, 600) + 5.0 * (x[:, 0] > 20)
    a, b = _voda(), _voda()
    a.update(x[:1]), b.update(x[:1])
    # a codebook of a few cells, so that cells repeat inside a batch
    for q in (a, b):
        q.set_state({**q.get_state(), "mu": np.array([[10.0, 10.0], [30.0, 30.0], [10.0, 30.0]]),
                     "rho": np.full(3, 1 / 3), "sigma": np.zeros((3, 2)),
                     "td_n": np.zeros((3, 4, len(q.directions), 2)),
                     "td_s": np.zeros((3, 4, len(q.directions), 2)), "td_ss": np.zeros((3, 4)),
                     "td_p": np.zeros((3, len(q.directions), 3))})
    for start in range(0, 600, 50):
        sl = slice(start, start + 50)
        k = a.assign(x[sl])
        for xi, ki, ai, ti in zip(x[sl], k, acts[sl], td[sl]):
            a.observe_td(xi, int(ki), int(ai), float(ti))
        b.observe_td_batch(x[sl], k, acts[sl], td[sl])
    for name in ("_n", "_s", "_ss", "_p"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-10, atol=1e-10)
    assert (a._blk_n, a._prev_blk > 0, a._settled, a.n_td) == (b._blk_n, b._prev_blk > 0, b._settled, b.n_td)
    np.testing.assert_allclose([a._blk_sum, a._prev_blk], [b._blk_sum, b._prev_blk], rtol=1e-12)
    qa, fa = a.split_scores()
    qb, fb = b.split_scores()
    assert np.array_equal(qa, qb) and np.array_equal(fa[qa], fb[qb])


def test_voda_batched_novelty_grows_one_codevector_per_novel_state():
    q = _voda(split_test=False, pace=False, novelty_radius=2.0, K_max=10)
    q.update_batch(np.array([[0.0, 0.0]]))
    far = np.array([[10.0, 0.0], [10.5, 0.0], [20.0, 0.0], [0.0, 20.0], [0.5, 0.5]])
    q.observe_td_batch(far, q.assign(far), np.zeros(5, dtype=int), np.zeros(5))
    events = q.update_batch(far[-1:])
    grown = [e for e in events if isinstance(e, Grow)]
    # [10.5, 0] is within the radius of [10, 0], grown just before it; [0.5, 0.5] is not novel
    assert len(grown) == 3
    assert {tuple(m) for m in q.mu[[e.child for e in grown]]} == {(10.0, 0.0), (20.0, 0.0), (0.0, 20.0)}
    assert q.update_batch(far[-1:]) == []  # nothing pending any more


def test_voda_pending_novel_states_survive_a_checkpoint():
    q = _voda(split_test=False, pace=False, novelty_radius=2.0)
    q.update_batch(np.array([[0.0, 0.0]]))
    far = np.array([[10.0, 0.0], [0.0, 20.0]])
    q.observe_td_batch(far, q.assign(far), np.zeros(2, dtype=int), np.zeros(2))
    r = _voda(split_test=False, pace=False, novelty_radius=2.0)
    r.set_state(q.get_state())
    assert [type(e) for e in r.update_batch(far[:1])] == [Grow, Grow]
    with pytest.raises(AgentConfigError, match="novel_batch"):
        r.set_state({**q.get_state(), "novel_batch": np.zeros((1, 3))})
