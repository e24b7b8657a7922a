"""Spatially correlated shadow fading on the map grid.

:func:`correlated_field` draws a zero-mean, unit-variance Gaussian random field on a regular
``(ny, nx)`` grid of cell side ``resolution`` [m] with the exponential correlation
``R(r) = exp(-r / d_cor)`` (``r`` the Euclidean distance between cell centres [m]), the
model of 3GPP TR 38.901 §7.6.3.1. Multiply by the shadow-fading sigma [dB] to get SF.

Method: circulant embedding. The grid is embedded in a periodic (torus) grid of
``M_y x M_x`` cells with ``M >= 2 n + ceil(pad * d_cor / resolution)`` per axis (then rounded
up to a fast FFT length), the covariance is evaluated at the wrapped lags
``min(k, M - k) * resolution`` and its 2-D FFT gives the eigenvalues ``lam`` of the
block-circulant covariance matrix. Because every in-grid lag ``k <= n - 1`` satisfies
``k <= M / 2``, the covariance restricted to the grid is exactly ``R``. The 2-D exponential
kernel is not guaranteed to have a non-negative circulant extension; the padding makes the
negative eigenvalues tiny (relative mass below 1e-3 for the sizes used here) and they are
clipped to zero, which perturbs the covariance by at most that mass (the field is then exact
up to this clipping; no rescaling is applied). With ``xi`` complex standard normal,
``Re(FFT2(sqrt(lam / M) * xi))`` restricted to the grid has exactly the clipped covariance.

Seeding: no global RNG. Each map field is drawn from its own generator,
:func:`field_generator` ``(seed, key)`` =
``default_rng(SeedSequence(entropy=seed, spawn_key=key))``; the radio map uses the key
``(crc32(cell_name), state)`` with state 0 = LOS, 1 = NLOS, so the field of a cell depends only
on the seed, its name and the state - not on the order or number of the other cells - and
fields of different cells/states are statistically independent (links to different gNBs
are uncorrelated, TR 38.901 §7.5).
"""

from __future__ import annotations

import zlib
from functools import lru_cache

import numpy as np
import scipy.fft

__all__ = ["correlated_field", "field_generator", "cell_field_key"]

#: Default padding beyond the 2n minimum, in decorrelation distances.
DEFAULT_PAD = 3.0


@lru_cache(maxsize=8)
def _sqrt_spectrum(shape: tuple[int, int], resolution: float, d_cor: float, pad: float
                   ) -> np.ndarray:
    """sqrt(lam / (M_y M_x)) of the embedded covariance, shape (M_y, M_x), read-only."""
    extra = int(np.ceil(pad * d_cor / resolution))
    my, mx = (scipy.fft.next_fast_len(2 * n + extra) for n in shape)
    ky = np.minimum(np.arange(my), my - np.arange(my)) * resolution
    kx = np.minimum(np.arange(mx), mx - np.arange(mx)) * resolution
    r = np.hypot(ky[:, None], kx[None, :])
    lam = scipy.fft.fft2(np.exp(-r / d_cor)).real
    lam = np.clip(lam, 0.0, None)  # clip tiny negative eigenvalues (see module docstring)
    out = np.sqrt(lam / (my * mx))
    out.setflags(write=False)
    return out


def correlated_field(shape: tuple[int, int], resolution: float, d_cor: float,
                     rng: np.random.Generator, pad: float = DEFAULT_PAD) -> np.ndarray:
    """Zero-mean unit-variance Gaussian field with correlation ``exp(-r / d_cor)``.

    Args:
        shape: grid shape ``(ny, nx)``, indexed ``[iy, ix]``.
        resolution: cell side [m].
        d_cor: decorrelation distance [m] (> 0).
        rng: the generator to draw from (consumed: 2 M_y M_x normals).
        pad: extra embedding padding in units of ``d_cor`` (see module docstring).

    Returns:
        (ny, nx) float64 array.
    """
    ny, nx = int(shape[0]), int(shape[1])
    if ny < 1 or nx < 1 or resolution <= 0 or d_cor <= 0:
        raise ValueError(f"bad field parameters shape={shape} resolution={resolution} "
                         f"d_cor={d_cor}")
    s = _sqrt_spectrum((ny, nx), float(resolution), float(d_cor), float(pad))
    xi = rng.standard_normal(s.shape) + 1j * rng.standard_normal(s.shape)
    z = scipy.fft.fft2(s * xi)
    return np.ascontiguousarray(z.real[:ny, :nx])


def field_generator(seed: int, key: tuple[int, ...]) -> np.random.Generator:
    """Independent generator for one field: ``SeedSequence(entropy=seed, spawn_key=key)``."""
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=key))


def cell_field_key(cell_name: str, los: bool) -> tuple[int, int]:
    """Spawn key of the shadowing field of one cell and state: ``(crc32(name), 0 LOS | 1 NLOS)``."""
    return (zlib.crc32(cell_name.encode("utf-8")), 0 if los else 1)
