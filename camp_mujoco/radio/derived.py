"""Maps derived from per-cell RSRP: serving cell, A3 handover region, SINR and throughput.

One function, :func:`derive_maps`, shared by the model-based builder
(:meth:`RadioMap.build`) and the measurement import (``io.import_measurements_csv``).

Definitions (all maps have shape (ny, nx); ``R_c`` is the RSRP of cell ``c`` [dBm]):

* **serving cell** ``s = argmax_c R_c`` (lowest index on ties): the cell a UE would be
  attached to without history.
* **A3 margin** ``m = R_s - R_n >= 0`` with ``n`` the strongest *neighbour* (second-best
  cell). TS 38.331 event A3 fires for neighbour ``n`` when ``M_n - Hys > M_p + Off``
  (cell-individual offsets zero). A UE served by the best cell therefore never hands over
  (that would need ``-m > Hys + Off``) while a UE still served by the weaker cell hands over
  to the best one only when ``m > Hys + Off``. Hence:

  **handover region** = ``m <= Hys + Off``: the band around the cell border where the
  serving cell depends on the path's history (which cell it came from), i.e. where the
  handover to the other cell will eventually trigger along a crossing path. With
  ``Off = 0`` this is the band ``|R_1 - R_2| <= Hys``. It grows with ``Hys`` (and with
  ``Off``). It requires ``Hys >= 0`` and ``Hys + Off >= 0`` (otherwise two equally strong
  cells ping-pong and no band exists; a ValueError is raised). A single-cell map has no
  region (all False, probability 0).

* **handover probability** (soft region): each RSRP measurement carries independent
  Gaussian noise of std ``sigma_m`` (``RadioConfig.measurement_noise_db``), so the measured
  margin has std ``sqrt(2) sigma_m`` and
  ``P_HO = Phi((Hys + Off - m) / (sqrt(2) sigma_m))``
  is the probability that the measured margin lies in the band (0.5 on its edge, -> 1 on the
  equal-RSRP border when ``Hys + Off >> sigma_m``). With ``sigma_m = 0`` it equals the
  region indicator.

* **SINR** of the serving cell, full load, co-channel deployment: every other cell's RSRP is
  interference on the same resource element, plus thermal noise per RE
  ``N = -174 dBm/Hz + 10 log10(SCS_s [Hz]) + NF`` (SCS the serving cell's NR subcarrier
  spacing, `BaseStation.subcarrier_spacing_hz`): ``SINR = R_s / (sum_{c != s} R_c + N)``
  in linear mW, reported in dB.

* **throughput** (truncated Shannon, TR 36.942 A.2): 0 if ``SINR < -10 dB``, else
  ``min(0.6 log2(1 + SINR), SE_max)`` b/s/Hz, times the serving cell's occupied bandwidth
  12 N_PRB SCS [MHz] -> Mbit/s. ``SE_max`` is ``RadioConfig.max_spectral_efficiency``,
  by default single-layer NR 256QAM (7.41 b/s/Hz, reached at SINR ~ 37 dB); TR 36.942's
  4.4 is LTE's.

All derived quantities are computed in float64 from the float32 RSRP (the stored values),
so they can be recomputed exactly from a saved map.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.special import ndtr

from camp_mujoco.radio.config import NR_MAX_SPECTRAL_EFFICIENCY

__all__ = ["derive_maps", "a3_margin_db", "THERMAL_NOISE_DBM_PER_HZ"]

#: Thermal noise power spectral density at 290 K [dBm/Hz].
THERMAL_NOISE_DBM_PER_HZ = -174.0
#: Truncated-Shannon parameters (TR 36.942 A.2).
SINR_MIN_DB = -10.0
SHANNON_ALPHA = 0.6
SPECTRAL_EFFICIENCY_MAX = NR_MAX_SPECTRAL_EFFICIENCY  # [b/s/Hz], the default cap


def a3_margin_db(rsrp_dbm: np.ndarray) -> np.ndarray:
    """Best minus second-best RSRP [dB], shape (ny, nx); +inf for a single cell.

    ``rsrp_dbm``: (C, ny, nx); computed in float64.
    """
    r = np.asarray(rsrp_dbm, dtype=np.float64)
    if r.shape[0] < 2:
        return np.full(r.shape[1:], np.inf)
    top2 = np.partition(r, r.shape[0] - 2, axis=0)[-2:]
    return top2[1] - top2[0]


def derive_maps(rsrp_dbm: np.ndarray, *, hysteresis_db: float, a3_offset_db: float,
                measurement_noise_db: float, noise_figure_db: float,
                subcarrier_spacing_hz: Sequence[float] | np.ndarray,
                bandwidth_mhz: Sequence[float] | np.ndarray,
                max_spectral_efficiency: float = SPECTRAL_EFFICIENCY_MAX
                ) -> dict[str, np.ndarray]:
    """Serving cell, handover region/probability, SINR and throughput from per-cell RSRP.

    Args:
        rsrp_dbm: (C, ny, nx) RSRP per resource element [dBm] (float32 values expected).
        hysteresis_db: A3 hysteresis Hys [dB] (>= 0).
        a3_offset_db: A3 offset Off [dB] (Hys + Off >= 0).
        measurement_noise_db: RSRP measurement-error std sigma_m [dB] (>= 0).
        noise_figure_db: UE noise figure [dB].
        subcarrier_spacing_hz: (C,) bandwidth of one resource element per cell [Hz].
        bandwidth_mhz: (C,) occupied bandwidth 12 N_PRB SCS per cell [MHz].
        max_spectral_efficiency: cap of the truncated Shannon bound [b/s/Hz] (> 0).

    Returns:
        dict with ``serving_cell`` (ny, nx) int32, ``handover_region`` (ny, nx) bool,
        ``handover_probability``, ``sinr_db``, ``throughput_mbps`` (ny, nx) float32.
    """
    r = np.asarray(rsrp_dbm, dtype=np.float32).astype(np.float64)
    if r.ndim != 3 or r.shape[0] < 1:
        raise ValueError(f"rsrp_dbm must have shape (C, ny, nx), got {r.shape}")
    n_cells = r.shape[0]
    scs = np.broadcast_to(np.asarray(subcarrier_spacing_hz, dtype=float), (n_cells,))
    bw = np.broadcast_to(np.asarray(bandwidth_mhz, dtype=float), (n_cells,))
    if hysteresis_db < 0 or hysteresis_db + a3_offset_db < 0:
        raise ValueError(f"need hysteresis_db >= 0 and hysteresis_db + a3_offset_db >= 0, got "
                         f"Hys={hysteresis_db}, Off={a3_offset_db}")
    if not max_spectral_efficiency > 0:
        raise ValueError(f"max_spectral_efficiency must be > 0, got {max_spectral_efficiency}")
    if measurement_noise_db < 0:
        raise ValueError(f"measurement_noise_db must be >= 0, got {measurement_noise_db}")

    serving = np.argmax(r, axis=0)
    best = np.take_along_axis(r, serving[None], axis=0)[0]

    band = hysteresis_db + a3_offset_db
    margin = a3_margin_db(r)
    region = margin <= band
    if n_cells < 2:
        prob = np.zeros(best.shape)
    elif measurement_noise_db == 0:
        prob = region.astype(float)
    else:
        prob = ndtr((band - margin) / (np.sqrt(2.0) * measurement_noise_db))

    lin = 10.0 ** (r / 10.0)  # mW per RE
    signal = 10.0 ** (best / 10.0)
    interference = np.maximum(lin.sum(axis=0) - signal, 0.0)
    noise_dbm = THERMAL_NOISE_DBM_PER_HZ + 10.0 * np.log10(scs) + noise_figure_db  # (C,)
    noise = 10.0 ** (noise_dbm[serving] / 10.0)
    sinr_lin = signal / (interference + noise)
    sinr_db = 10.0 * np.log10(sinr_lin)
    se = np.minimum(SHANNON_ALPHA * np.log2(1.0 + sinr_lin), max_spectral_efficiency)
    se = np.where(sinr_db < SINR_MIN_DB, 0.0, se)
    return {
        "serving_cell": serving.astype(np.int32),
        "handover_region": region,
        "handover_probability": prob.astype(np.float32),
        "sinr_db": sinr_db.astype(np.float32),
        "throughput_mbps": (se * bw[serving]).astype(np.float32),
    }
