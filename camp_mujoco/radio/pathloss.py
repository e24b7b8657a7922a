"""3GPP TR 38.901 (Table 7.4.1-1) path loss for the indoor factory and indoor hotspot scenarios.

Distances are 3-D distances ``d3d`` [m] between the gNB antenna and the UE antenna, carrier
frequencies ``fc`` [GHz], path loss in dB (a positive number).

=========  ==========================================================================  =======
model      NLOS formula (LOS: ``PL_LOS``)                                              sigma
=========  ==========================================================================  =======
InF (all)  LOS: 31.84 + 21.50 log10(d) + 19.00 log10(fc)                               4.3 dB
InF-SL     max(PL_LOS, 33 + 25.5 log10(d) + 20 log10(fc))                              5.7 dB
InF-DL     max(PL_LOS, PL_SL, 18.6 + 35.7 log10(d) + 20 log10(fc))                     7.2 dB
InF-SH     max(PL_LOS, 32.4 + 23.0 log10(d) + 20 log10(fc))                            5.9 dB
InF-DH     max(PL_LOS, 33.63 + 21.9 log10(d) + 20 log10(fc))                           4.0 dB
InH        LOS: 32.4 + 17.3 log10(d) + 20 log10(fc)                                    3 dB
InH        NLOS: max(PL_LOS, 17.30 + 38.3 log10(d) + 24.9 log10(fc))                   8.03 dB
=========  ==========================================================================  =======

Validity: InF 1 m <= d <= 600 m, InH 1 m <= d <= 150 m; 0.5 GHz <= fc <= 100 GHz for both.
Values outside raise :class:`~camp_mujoco.radio.errors.PathLossRangeError` (these functions
never clamp; the map builder clamps map cells closer than 1 m itself, see ``radiomap``).

Shadow-fading decorrelation distance (Table 7.5-6 / 7.6.3.1-2): InF 10 m (LOS and NLOS),
InH 10 m LOS and 6 m NLOS.
"""

from __future__ import annotations

import numpy as np

from camp_mujoco.radio.config import PATH_LOSS_MODELS
from camp_mujoco.radio.errors import PathLossRangeError

__all__ = [
    "path_loss_db",
    "path_loss_los_db",
    "path_loss_nlos_db",
    "shadow_fading_sigma_db",
    "decorrelation_distance_m",
    "distance_range_m",
    "FREQUENCY_RANGE_GHZ",
]

#: Carrier frequencies accepted by every model [GHz].
FREQUENCY_RANGE_GHZ: tuple[float, float] = (0.5, 100.0)

_DISTANCE_RANGE_M = {"InF": (1.0, 600.0), "InH": (1.0, 150.0)}
# NLOS shadow-fading sigma [dB]; LOS sigma is per family.
_SIGMA_NLOS_DB = {"InF-SL": 5.7, "InF-DL": 7.2, "InF-SH": 5.9, "InF-DH": 4.0, "InH": 8.03}
_SIGMA_LOS_DB = {"InF": 4.3, "InH": 3.0}
_DCOR_M = {"InF": (10.0, 10.0), "InH": (10.0, 6.0)}  # (LOS, NLOS)


def _family(model: str) -> str:
    if model not in PATH_LOSS_MODELS:
        raise ValueError(f"unknown path-loss model {model!r}; expected one of {PATH_LOSS_MODELS}")
    return "InH" if model == "InH" else "InF"


def distance_range_m(model: str) -> tuple[float, float]:
    """Validity interval ``(d_min, d_max)`` of the 3-D distance for ``model`` [m]."""
    return _DISTANCE_RANGE_M[_family(model)]


def _check(model: str, d3d_m: np.ndarray, fc_ghz: np.ndarray) -> None:
    lo, hi = distance_range_m(model)
    bad = ~((d3d_m >= lo) & (d3d_m <= hi))  # also catches NaN
    if bad.any():
        raise PathLossRangeError(model, "distance", d3d_m[bad].flat[0], (lo, hi))
    flo, fhi = FREQUENCY_RANGE_GHZ
    bad = ~((fc_ghz >= flo) & (fc_ghz <= fhi))
    if bad.any():
        raise PathLossRangeError(model, "frequency", fc_ghz[bad].flat[0], (flo, fhi))


def path_loss_los_db(model: str, d3d_m: np.ndarray | float, fc_ghz: np.ndarray | float
                     ) -> np.ndarray:
    """LOS path loss [dB]; ``d3d_m`` [m] and ``fc_ghz`` [GHz] broadcast together."""
    d = np.asarray(d3d_m, dtype=float)
    fc = np.asarray(fc_ghz, dtype=float)
    _check(model, d, fc)
    return _pl_los(_family(model), d, fc)


def _pl_los(family: str, d: np.ndarray, fc: np.ndarray) -> np.ndarray:
    if family == "InF":
        return 31.84 + 21.50 * np.log10(d) + 19.00 * np.log10(fc)
    return 32.4 + 17.3 * np.log10(d) + 20.0 * np.log10(fc)


def path_loss_nlos_db(model: str, d3d_m: np.ndarray | float, fc_ghz: np.ndarray | float
                      ) -> np.ndarray:
    """NLOS path loss [dB] including the standard's max(...) clauses (see module table)."""
    d = np.asarray(d3d_m, dtype=float)
    fc = np.asarray(fc_ghz, dtype=float)
    _check(model, d, fc)
    family = _family(model)
    los = _pl_los(family, d, fc)
    lg_d, lg_f = np.log10(d), np.log10(fc)
    if model == "InH":
        return np.maximum(los, 17.30 + 38.3 * lg_d + 24.9 * lg_f)
    sl = 33.0 + 25.5 * lg_d + 20.0 * lg_f
    if model == "InF-SL":
        return np.maximum(los, sl)
    if model == "InF-DL":
        return np.maximum.reduce(np.broadcast_arrays(los, sl, 18.6 + 35.7 * lg_d + 20.0 * lg_f))
    if model == "InF-SH":
        return np.maximum(los, 32.4 + 23.0 * lg_d + 20.0 * lg_f)
    return np.maximum(los, 33.63 + 21.9 * lg_d + 20.0 * lg_f)  # InF-DH


def path_loss_db(model: str, d3d_m: np.ndarray | float, fc_ghz: np.ndarray | float,
                 los: np.ndarray | bool) -> np.ndarray:
    """Path loss [dB] for LOS or NLOS links.

    Args:
        model: one of ``PATH_LOSS_MODELS`` ("InF-SL", "InF-DL", "InF-SH", "InF-DH", "InH").
        d3d_m: 3-D distance [m], any shape.
        fc_ghz: carrier frequency [GHz], broadcastable with ``d3d_m``.
        los: line-of-sight flag, broadcastable with ``d3d_m`` (True: LOS formula).

    Returns:
        float array of the broadcast shape [dB].

    Raises:
        PathLossRangeError: a distance or frequency outside the model's validity range.
        ValueError: unknown model.
    """
    los = np.asarray(los, dtype=bool)
    return np.where(los, path_loss_los_db(model, d3d_m, fc_ghz),
                    path_loss_nlos_db(model, d3d_m, fc_ghz))


def shadow_fading_sigma_db(model: str, los: np.ndarray | bool) -> np.ndarray:
    """Log-normal shadow-fading standard deviation [dB], same shape as ``los``."""
    s_los = _SIGMA_LOS_DB[_family(model)]
    return np.where(np.asarray(los, dtype=bool), s_los, _SIGMA_NLOS_DB[model])


def decorrelation_distance_m(model: str, los: bool) -> float:
    """Shadow-fading decorrelation distance [m]: InF 10 m; InH 10 m LOS, 6 m NLOS."""
    d_los, d_nlos = _DCOR_M[_family(model)]
    return d_los if los else d_nlos
