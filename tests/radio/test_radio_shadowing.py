"""Correlated shadowing: unit variance and exp(-r/d_cor) correlation over a seed ensemble."""

from __future__ import annotations

import math

import numpy as np
import pytest

from camp_mujoco.radio.shadowing import cell_field_key, correlated_field, field_generator

N_SEEDS = 60
SHAPE = (80, 80)
RES = 0.5
D_COR = 5.0


@pytest.fixture(scope="module")
def ensemble() -> np.ndarray:
    return np.stack([correlated_field(SHAPE, RES, D_COR, field_generator(s, (7, 0)))
                     for s in range(N_SEEDS)])


def test_shape_and_dtype(ensemble):
    assert ensemble.shape == (N_SEEDS, *SHAPE)
    assert ensemble.dtype == np.float64


def test_ensemble_mean_zero_and_std_one(ensemble):
    assert abs(ensemble.mean()) < 0.1
    assert ensemble.std() == pytest.approx(1.0, rel=0.10)
    # per-cell std over the seeds (no spatial averaging) is also ~1 everywhere on average
    assert ensemble.std(axis=0).mean() == pytest.approx(1.0, rel=0.10)


@pytest.mark.parametrize("axis", [1, 2])
def test_correlation_at_lags(ensemble, axis):
    def corr(lag_cells: int) -> float:
        a = np.take(ensemble, range(SHAPE[axis - 1] - lag_cells), axis=axis)
        b = np.take(ensemble, range(lag_cells, SHAPE[axis - 1]), axis=axis)
        return float((a * b).mean() / np.sqrt((a * a).mean() * (b * b).mean()))

    lag = int(round(D_COR / RES))
    assert corr(lag) == pytest.approx(math.exp(-1.0), abs=0.05)
    assert corr(lag // 2) == pytest.approx(math.exp(-0.5), abs=0.05)


def test_embedded_covariance_is_exact_on_the_grid():
    # The covariance the generator realises is ifft2(lambda); on in-grid lags it must equal
    # exp(-r / d_cor) (up to the clipped negative eigenvalues, tiny here).
    from camp_mujoco.radio.shadowing import _sqrt_spectrum

    s = _sqrt_spectrum(SHAPE, RES, D_COR, 3.0)
    cov = np.fft.ifft2(s**2 * s.size).real
    iy, ix = np.meshgrid(np.arange(SHAPE[0]), np.arange(SHAPE[1]), indexing="ij")
    expected = np.exp(-np.hypot(iy, ix) * RES / D_COR)
    np.testing.assert_allclose(cov[:SHAPE[0], :SHAPE[1]], expected, atol=1e-3)


def test_diagonal_correlation_uses_euclidean_distance(ensemble):
    k = int(round(D_COR / RES / math.sqrt(2)))  # diagonal lag of ~d_cor
    a, b = ensemble[:, :-k, :-k], ensemble[:, k:, k:]
    r = k * RES * math.sqrt(2)
    assert float((a * b).mean() / a.std() / b.std()) == pytest.approx(math.exp(-r / D_COR),
                                                                      abs=0.05)


def test_deterministic_per_seed_and_key():
    f1 = correlated_field((20, 30), 1.0, 10.0, field_generator(3, (1, 0)))
    f2 = correlated_field((20, 30), 1.0, 10.0, field_generator(3, (1, 0)))
    f3 = correlated_field((20, 30), 1.0, 10.0, field_generator(3, (1, 1)))
    f4 = correlated_field((20, 30), 1.0, 10.0, field_generator(4, (1, 0)))
    np.testing.assert_array_equal(f1, f2)
    assert not np.allclose(f1, f3) and not np.allclose(f1, f4)


def test_cell_keys_differ_by_name_and_state():
    assert cell_field_key("a", True) != cell_field_key("a", False)
    assert cell_field_key("a", True) != cell_field_key("b", True)
    assert cell_field_key("a", True) == cell_field_key("a", True)


def test_bad_parameters_raise():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError):
        correlated_field((10, 10), 0.0, 10.0, rng)
    with pytest.raises(ValueError):
        correlated_field((10, 10), 1.0, -1.0, rng)
