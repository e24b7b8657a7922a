"""Divergences and online normalisation against values computed by hand / by numpy."""

import math

import numpy as np
import pytest

from camp_mujoco.agents import (
    AgentConfigError,
    GeneralizedI,
    Mahalanobis,
    OnlineCovariance,
    SquaredEuclidean,
    WelfordNormalizer,
    make_divergence,
)


def test_squared_euclidean_by_hand():
    d = SquaredEuclidean()
    assert d(np.array([1.0, 2.0]), np.array([4.0, 6.0])) == pytest.approx(25.0)
    m = d.pairwise(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[1.0, 0.0], [3.0, 1.0]]))
    np.testing.assert_allclose(m, [[1.0, 10.0], [1.0, 4.0]])


def test_mahalanobis_by_hand():
    d = Mahalanobis(2)
    # S^-1 = [[2, 1], [1, 3]], diff = (1, -2): 2*1 + 2*1*(1)(-2) + 3*4 = 2 - 4 + 12 = 10
    d.set_precision(np.array([[2.0, 1.0], [1.0, 3.0]]))
    assert d(np.array([1.0, 0.0]), np.array([0.0, 2.0])) == pytest.approx(10.0)


def test_mahalanobis_online_covariance_whitens():
    # Data with variances 4 and 1/4, uncorrelated: S^-1 = diag(1/4, 4) once estimated.
    d = Mahalanobis(2, refresh_every=1)
    assert d(np.array([2.0, 0.0]), np.zeros(2)) == pytest.approx(4.0)  # identity before data
    pts = np.array([[2.0, 0.5], [-2.0, -0.5], [2.0, -0.5], [-2.0, 0.5]])
    d.observe(pts)
    # sample covariance (ddof=1) of pts: var_x = 16/3, var_y = 1/3
    assert d(np.array([2.0, 0.0]), np.zeros(2)) == pytest.approx(4.0 / (16.0 / 3.0), rel=1e-5)
    assert d(np.array([0.0, 1.0]), np.zeros(2)) == pytest.approx(3.0, rel=1e-5)


def test_generalized_i_divergence_by_hand():
    d = GeneralizedI()
    # x=(1,2), y=(2,1): 1*ln(1/2) - 1 + 2 + 2*ln 2 - 2 + 1 = ln 2
    assert d(np.array([1.0, 2.0]), np.array([2.0, 1.0])) == pytest.approx(math.log(2.0))
    assert d(np.array([3.0, 0.5]), np.array([3.0, 0.5])) == pytest.approx(0.0)


def test_make_divergence_rejects_unknown():
    with pytest.raises(AgentConfigError, match="divergence must be one of"):
        make_divergence("cosine", 2)
    with pytest.raises(AgentConfigError, match="bad parameters"):
        make_divergence("euclidean", 2, floor=1.0)


def test_welford_matches_numpy():
    rng = np.random.default_rng(3)
    data = rng.normal([1.0, -2.0, 5.0], [0.5, 2.0, 10.0], size=(257, 3))
    w = WelfordNormalizer(3)
    w.update(data[:100])
    for row in data[100:]:
        w.update(row)
    np.testing.assert_allclose(w.mean, data.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(w.var, data.var(axis=0, ddof=1), rtol=1e-10)
    z = w.transform(data)
    np.testing.assert_allclose(z, (data - data.mean(0)) / np.sqrt(data.var(0, ddof=1) + 1e-8), rtol=1e-9)


def test_welford_small_case_by_hand():
    w = WelfordNormalizer(1)
    for v in (2.0, 4.0, 9.0):
        w.update(np.array([v]))
    assert w.mean[0] == pytest.approx(5.0)
    assert w.var[0] == pytest.approx(13.0)  # ((-3)^2 + (-1)^2 + 4^2) / 2


def test_online_covariance_matches_numpy():
    rng = np.random.default_rng(4)
    data = rng.multivariate_normal([0, 1], [[2.0, 0.8], [0.8, 1.0]], size=300)
    c = OnlineCovariance(2)
    c.update(data)
    np.testing.assert_allclose(c.cov, np.cov(data.T), rtol=1e-10)
