"""ODA: Gibbs probabilities, one SA step, annealing on Gaussian islands, hyperparameter checks."""

import math

import numpy as np
import pytest

from camp_mujoco.agents import AgentConfigError, ODAQuantizer, ObservationError, Split, make_quantizer

E1 = math.exp(-1.0)


def _two_codevectors(mode="batch"):
    """K=2 at mu=(0,0),(1,0), rho=1/2 each, T=1, first SA step size beta=1/(1+1)=1/2."""
    q = ODAQuantizer(2, K_max=8, T_max=1.0, T_min=0.01, bb_init=1.0, bb_step=1.0, conv_count=1000,
                     update_mode=mode, init_codevector=[0.0, 0.0])
    q.mu = np.array([[0.0, 0.0], [1.0, 0.0]])
    q.rho = np.array([0.5, 0.5])
    q.sigma = q.mu * q.rho[:, None]
    q.perturbed = True
    return q


def test_gibbs_probabilities_by_hand():
    q = _two_codevectors()
    # x=(1,0): d = (1, 0); p0 = e^-1 / (e^-1 + 1) = 0.2689414
    np.testing.assert_allclose(q.gibbs(np.array([1.0, 0.0])), [E1 / (1 + E1), 1 / (1 + E1)])
    np.testing.assert_allclose(q.gibbs(np.array([1.0, 0.0])), [0.2689414, 0.7310586], atol=1e-7)
    q.rho = np.array([0.75, 0.25])  # prior weights: p0 = 0.75 e^-1 / (0.75 e^-1 + 0.25)
    assert q.gibbs(np.array([1.0, 0.0]))[0] == pytest.approx(0.75 * E1 / (0.75 * E1 + 0.25))


def test_one_sa_step_batch_by_hand():
    q = _two_codevectors("batch")
    q.update(np.array([1.0, 0.0]))
    p0, p1 = 0.2689414, 0.7310586
    # rho <- rho + 1/2 (p - rho); sigma <- sigma + 1/2 (p x - sigma); mu = sigma / rho
    np.testing.assert_allclose(q.rho, [0.5 + 0.5 * (p0 - 0.5), 0.5 + 0.5 * (p1 - 0.5)], atol=1e-7)
    np.testing.assert_allclose(q.rho, [0.3844707, 0.6155293], atol=1e-7)
    np.testing.assert_allclose(q.sigma, [[0.1344707, 0.0], [0.6155293, 0.0]], atol=1e-7)
    np.testing.assert_allclose(q.mu, [[0.1344707 / 0.3844707, 0.0], [1.0, 0.0]], atol=1e-7)


def test_one_sa_step_sequential_by_hand():
    q = _two_codevectors("sequential")
    q.update(np.array([1.0, 0.0]))
    # codevector 0 as in the batch case ...
    rho0, mu0 = 0.3844707, 0.1344707 / 0.3844707          # mu0 = 0.3497553
    # ... then codevector 1 sees the moved codevector 0: g0 = rho0 exp(-(1 - mu0)^2), g1 = 0.5
    g0 = rho0 * math.exp(-((1.0 - mu0) ** 2))
    p1 = 0.5 / (0.5 + g0)
    np.testing.assert_allclose(q.rho, [rho0, 0.5 + 0.5 * (p1 - 0.5)], atol=1e-7)
    assert q.rho[1] == pytest.approx(0.58249, abs=1e-5)   # vs 0.61553 in the batch form
    np.testing.assert_allclose(q.mu[0], [mu0, 0.0], atol=1e-7)


def _reference_sequential_step(mu, rho, sigma, x, T, beta):
    """Alg. 6 lines 6-8 literally, O(K^2 d): recompute every divergence for each k."""
    mu, rho, sigma = mu.copy(), rho.copy(), sigma.copy()
    for k in range(len(rho)):
        d = ((x - mu) ** 2).sum(axis=1)
        w = rho * np.exp(-d / T)
        p = w[k] / w.sum()
        rho[k] += beta * (p - rho[k])
        sigma[k] += beta * (p * x - sigma[k])
        mu[k] = sigma[k] / rho[k]
    return mu, rho, sigma


def test_sequential_form_equals_literal_algorithm():
    rng = np.random.default_rng(0)
    q = ODAQuantizer(3, K_max=16, T_max=0.5, T_min=0.01, conv_count=10**6, update_mode="sequential")
    q.mu = rng.normal(size=(6, 3))
    q.rho = rng.dirichlet(np.ones(6))
    q.sigma = q.mu * q.rho[:, None]
    q.perturbed = True
    q.initialized = True
    mu, rho, sigma = q.mu.copy(), q.rho.copy(), q.sigma.copy()
    for i in range(20):
        x = rng.normal(size=3)
        beta = 1.0 / (1.0 + q.bb)
        mu, rho, sigma = _reference_sequential_step(mu, rho, sigma, x, q.T, beta)
        q.update(x)
    np.testing.assert_allclose(q.mu, mu, rtol=1e-10)
    np.testing.assert_allclose(q.rho, rho, rtol=1e-10)


MEANS = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0], [4.0, 4.0], [2.0, 2.0]])


def _islands(seed=0, n=1500, std=0.3):
    rng = np.random.default_rng(seed)
    x = np.concatenate([m + std * rng.standard_normal((n, 2)) for m in MEANS])
    return x[rng.permutation(len(x))]


@pytest.mark.parametrize("mode", ["batch", "sequential"])
def test_five_islands_give_five_codevectors_at_the_true_means(mode):
    x = _islands()
    # T_min = 0.25 is above the islands' critical temperature 2 * 0.3^2 = 0.18 but below the
    # one that separates the islands, so exactly one codevector per island survives.
    q = ODAQuantizer(2, K_max=32, T_max=9.0, T_min=0.25, conv_tol=1e-3, update_mode=mode, seed=1)
    n = 0
    while not q.done and n < 60000:
        q.update(x[n % len(x)])
        n += 1
    assert q.done
    assert q.K == 5
    # each true mean has one codevector within 0.1 (island std 0.3; a level averages a few
    # hundred samples, so the SA estimate is off by a few hundredths)
    d = np.sqrt(((MEANS[:, None, :] - q.mu[None, :, :]) ** 2).sum(-1))
    assert np.all(d.min(axis=1) < 0.1)
    assert sorted(d.argmin(axis=1).tolist()) == [0, 1, 2, 3, 4]
    np.testing.assert_allclose(q.rho.sum(), 1.0, atol=0.02)


def test_high_temperature_keeps_all_codevectors_at_the_data_mean():
    x = _islands()
    q = ODAQuantizer(2, K_max=32, T_max=100.0, T_min=50.0, gamma=0.9, conv_tol=1e-4, seed=2)
    events = q.update(x[:5000])
    assert any(isinstance(e, Split) for e in events)  # the copy was made and then merged back
    assert q.done and q.K == 1
    np.testing.assert_allclose(q.mu[0], x[:5000].mean(axis=0), atol=0.1)


def test_K_never_exceeds_K_max_and_events_track_K():
    x = _islands(seed=5, n=400)
    q = ODAQuantizer(2, K_max=3, T_max=9.0, T_min=1e-3, seed=0)
    k = q.K
    for row in np.concatenate([x, x, x]):
        for ev in q.update(row):
            k += 1 if isinstance(ev, Split) else -1
        assert q.K == k <= 3
    assert q.done


def test_mahalanobis_oda_runs_and_normalises_scale():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal([0, 0], [100.0, 0.1], (800, 2)), rng.normal([0, 3], [100.0, 0.1], (800, 2))])
    x = x[rng.permutation(len(x))]
    q = ODAQuantizer(2, K_max=2, T_max=9.0, T_min=1e-3, divergence="mahalanobis", seed=0)
    for i in range(20000):
        q.update(x[i % len(x)])
        if q.done:
            break
    assert q.K == 2
    # whitened space: the split is along y (the bimodal axis), not along the wide x axis
    assert abs(q.mu[0, 1] - q.mu[1, 1]) > 2.0


@pytest.mark.parametrize(
    "params, field",
    [
        ({"T_min": 1.0, "T_max": 0.5}, "T_min"),
        ({"T_min": 1.0, "T_max": 1.0}, "T_min"),
        ({"K_max": 0}, "K_max"),
        ({"gamma": 1.5}, "gamma"),
        ({"gamma": 0.0}, "gamma"),
        ({"T_max": float("nan")}, "T_max"),
        ({"update_mode": "parallel"}, "update_mode"),
        ({"divergence": "l1"}, "divergence"),
    ],
)
def test_bad_oda_hyperparameters_raise(params, field):
    with pytest.raises(AgentConfigError, match=field):
        make_quantizer("oda", dim=2, **params)


def test_oda_rejects_bad_states():
    q = ODAQuantizer(2)
    with pytest.raises(ObservationError, match="shape"):
        q.update(np.zeros(3))
    with pytest.raises(ObservationError, match="NaN"):
        q.update(np.array([0.0, np.nan]))


def test_i_divergence_oda_on_positive_islands():
    rng = np.random.default_rng(2)
    means = np.array([[1.0, 5.0], [5.0, 1.0]])
    x = np.concatenate([m * np.exp(0.05 * rng.standard_normal((1000, 2))) for m in means])
    x = x[rng.permutation(len(x))]
    # I-divergence between the two means: 8 ln 5 ~ 12.9; within an island ~ 0.01
    q = ODAQuantizer(2, K_max=8, T_max=20.0, T_min=0.5, conv_tol=1e-3, conv_count=200,
                     divergence="i_divergence", seed=0)
    n = 0
    while not q.done and n < 40000:
        q.update(x[n % len(x)])
        n += 1
    assert q.K == 2
    # the centroid of every Bregman divergence is the arithmetic mean (~ m * 1.00125 here)
    d = np.abs(means[:, None, :] - q.mu[None, :, :]).max(-1)
    assert np.all(d.min(axis=1) < 0.05)
    with pytest.raises(ObservationError, match="positive"):
        q.done = False
        q.update(np.array([-1.0, 1.0]))


def test_track_step_keeps_following_the_data_after_annealing():
    from camp_mujoco.agents.quantizers import make_quantizer

    rng = np.random.default_rng(0)
    first = rng.normal([0.0, 0.0], 0.3, size=(4000, 2))
    later = rng.normal([5.0, 0.0], 0.3, size=(4000, 2))  # the distribution moves
    frozen = make_quantizer("oda", dim=2, K_max=4, T_max=10.0, T_min=0.5, seed=0)
    tracking = make_quantizer("oda", dim=2, K_max=4, T_max=10.0, T_min=0.5, track_step=0.01,
                              seed=0)
    for q in (frozen, tracking):
        q.update(first)
        assert q.done
    before = frozen.codevectors.copy()
    k_before = tracking.K
    for q in (frozen, tracking):
        q.update(later)
    np.testing.assert_array_equal(frozen.codevectors, before)  # the published behaviour
    assert tracking.K == k_before  # no more splits, merges or prunes
    assert tracking.codevectors[:, 0].max() > 4.0  # some codevector moved to the new data
    with pytest.raises(Exception, match="track_step"):
        make_quantizer("oda", dim=2, track_step=1.5)


def test_track_temperature_sets_the_temperature_tracking_runs_at():
    from camp_mujoco.agents.quantizers import make_quantizer

    rng = np.random.default_rng(1)
    data = np.concatenate([rng.normal([-3.0, 0.0], 0.3, size=(3000, 2)),
                           rng.normal([3.0, 0.0], 0.3, size=(3000, 2))])
    rng.shuffle(data)
    later = rng.normal([3.0, 0.0], 0.3, size=(6000, 2))  # only the right cluster is visited
    kw = dict(dim=2, K_max=2, T_max=100.0, T_min=0.01, seed=0)  # the budget ends annealing
    at_end = make_quantizer("oda", track_step=0.01, **kw)
    cold = make_quantizer("oda", track_step=0.01, track_temperature=0.5, **kw)
    frozen = make_quantizer("oda", track_temperature=0.5, **kw)  # no tracking: no effect
    for q in (at_end, cold, frozen):
        q.update(data)
        assert q.done and q.K == 2 and q.codevectors[:, 0].min() < -1.5
    assert at_end.T > 1.0 and frozen.T == at_end.T and cold.T == 0.5
    for q in (at_end, cold):
        q.update(later)
    # at the end temperature the right cluster's states reach the left codevector too, and
    # both end on the right (candidate 27's collapse); at 0.5 each follows its own cell
    assert at_end.codevectors[:, 0].min() > 2.5
    assert cold.codevectors[:, 0].min() < -2.5 and cold.codevectors[:, 0].max() > 2.5
    assert cold.get_params()["track_temperature"] == 0.5
    with pytest.raises(Exception, match="track_temperature"):
        make_quantizer("oda", dim=2, track_step=0.01, track_temperature=0.0)
