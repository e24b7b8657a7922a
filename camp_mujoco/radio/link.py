"""Link quality at a point for a given serving cell: SINR and truncated-Shannon throughput.

The same definitions as the maps of `camp_mujoco.radio.derived` (full load, co-channel
interference from every other cell, thermal noise per resource element), but for an
arbitrary serving cell: along a path the A3 rule keeps the old cell for a while after a
neighbour becomes stronger, so the robot's link is not the best-cell map's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from camp_mujoco.radio.derived import (SHANNON_ALPHA, SINR_MIN_DB, SPECTRAL_EFFICIENCY_MAX,
                                       THERMAL_NOISE_DBM_PER_HZ)

__all__ = ["noise_per_re_dbm", "serving_link", "serving_link_at_point"]


def noise_per_re_dbm(base_stations: Sequence, noise_figure_db: float) -> np.ndarray:
    """Thermal noise per resource element of each cell [dBm], shape (C,): -174 dBm/Hz over
    the cell's NR subcarrier spacing (`BaseStation.subcarrier_spacing_hz`) plus the noise
    figure."""
    scs = np.array([s.subcarrier_spacing_hz for s in base_stations], dtype=float)
    return THERMAL_NOISE_DBM_PER_HZ + 10.0 * np.log10(scs) + noise_figure_db


def serving_link(rsrp_dbm: np.ndarray, serving: np.ndarray | int, noise_dbm: np.ndarray,
                 bandwidth_mhz: np.ndarray,
                 max_spectral_efficiency: float = SPECTRAL_EFFICIENCY_MAX
                 ) -> tuple[np.ndarray, np.ndarray]:
    """SINR [dB] and throughput [Mbit/s] when ``serving`` serves.

    Args:
        rsrp_dbm: (..., C) RSRP of every cell [dBm].
        serving: (...) int serving-cell index (broadcast against the leading axes).
        noise_dbm: (C,) noise per resource element of each cell [dBm].
        bandwidth_mhz: (C,) occupied bandwidth 12 N_PRB SCS of each cell [MHz]
            (`BaseStation.occupied_bandwidth_mhz`).
        max_spectral_efficiency: cap of the truncated Shannon bound [b/s/Hz]
            (``RadioConfig.max_spectral_efficiency``).

    Returns:
        ``(sinr_db, throughput_mbps)``, each of shape (...).
    """
    r = np.asarray(rsrp_dbm, dtype=float)
    s = np.broadcast_to(np.asarray(serving, dtype=int), r.shape[:-1])
    lin = 10.0 ** (r / 10.0)
    signal = np.take_along_axis(lin, s[..., None], axis=-1)[..., 0]
    interference = np.maximum(lin.sum(axis=-1) - signal, 0.0)
    noise = 10.0 ** (np.asarray(noise_dbm, dtype=float)[s] / 10.0)
    sinr = signal / (interference + noise)
    sinr_db = 10.0 * np.log10(sinr)
    se = np.minimum(SHANNON_ALPHA * np.log2(1.0 + sinr), max_spectral_efficiency)
    se = np.where(sinr_db < SINR_MIN_DB, 0.0, se)
    return sinr_db, se * np.asarray(bandwidth_mhz, dtype=float)[s]


def serving_link_at_point(rsrp_dbm: np.ndarray, serving: int, noise_dbm: np.ndarray,
                          bandwidth_mhz: np.ndarray,
                          max_spectral_efficiency: float = SPECTRAL_EFFICIENCY_MAX
                          ) -> tuple[float, float]:
    """`serving_link` for one point, ``rsrp_dbm`` (C,), in plain Python floats: the same
    numbers, several times cheaper for the few cells of a scenario (the env's inner loop)."""
    values = (rsrp_dbm if type(rsrp_dbm) is list  # a list of floats as it is
              else np.asarray(rsrp_dbm, dtype=float).tolist())
    lin = [10.0 ** (r / 10.0) for r in values]
    signal = lin[serving]
    interference = max(sum(lin) - signal, 0.0)
    sinr = signal / (interference + 10.0 ** (float(noise_dbm[serving]) / 10.0))
    sinr_db = 10.0 * math.log10(sinr)
    if sinr_db < SINR_MIN_DB:
        return sinr_db, 0.0
    se = min(SHANNON_ALPHA * math.log2(1.0 + sinr), max_spectral_efficiency)
    return sinr_db, se * float(bandwidth_mhz[serving])
