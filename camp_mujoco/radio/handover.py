"""Stateful A3 handover decision along a path (3GPP TS 38.331 event A3, no L3 filter).

Rules, with ``p`` the serving cell and ``M`` the RSRP [dBm] passed to each ``update``:

* The *entering condition* for neighbour ``n != p`` is ``M_n - Hys > M_p + Off``
  (cell-individual offsets zero).
* Each neighbour has a timer. At every ``update(rsrp, dt_s)`` the condition is evaluated on
  the given sample, which is taken to represent the preceding interval ``dt_s``: where it
  holds the neighbour's timer grows by ``dt_s``, where it does not the timer resets to 0
  (the condition must hold *continuously* for the whole time-to-trigger).
* When at least one timer reaches ``TTT`` (``timer >= TTT - 1e-9``) the UE hands over to the
  strongest of those neighbours, all timers reset and ``update`` returns True. With
  ``TTT = 0`` the handover happens at the first update where the condition holds.

Because a handover back needs ``M_p_old - Hys > M_n + Off`` the UE does not ping-pong while
the two cells differ by less than ``Hys + Off`` (the handover region of ``derived``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["A3HandoverTracker"]

_EPS = 1e-9


class A3HandoverTracker:
    """A3 event with hysteresis, offset and time-to-trigger, tracking the serving cell.

    Args:
        hysteresis_db: Hys [dB] (>= 0).
        offset_db: Off [dB].
        time_to_trigger_s: TTT [s] (>= 0).
        n_cells: number of cells C.

    Attributes:
        serving: index of the serving cell (None before ``reset``).
        timers_s: (C,) how long each neighbour's entering condition has held [s].
        n_handovers: handovers since the last ``reset``.
    """

    def __init__(self, hysteresis_db: float, offset_db: float, time_to_trigger_s: float,
                 n_cells: int):
        if hysteresis_db < 0 or time_to_trigger_s < 0 or n_cells < 1:
            raise ValueError(f"need hysteresis_db >= 0, time_to_trigger_s >= 0, n_cells >= 1; "
                             f"got {hysteresis_db}, {time_to_trigger_s}, {n_cells}")
        self.hysteresis_db = float(hysteresis_db)
        self.offset_db = float(offset_db)
        self.time_to_trigger_s = float(time_to_trigger_s)
        self.n_cells = int(n_cells)
        self.serving: int | None = None
        self.timers_s = np.zeros(self.n_cells)
        self.n_handovers = 0

    def _check(self, rsrp: np.ndarray) -> np.ndarray:
        r = np.asarray(rsrp, dtype=float).reshape(-1)
        if r.shape != (self.n_cells,) or not np.isfinite(r).all():
            raise ValueError(f"rsrp must be {self.n_cells} finite values, got {rsrp!r}")
        return r

    def reset(self, rsrp: np.ndarray, serving: int | None = None) -> int:
        """Attach to ``serving`` (default: the strongest cell of ``rsrp`` (C,) [dBm]); clear
        timers and the handover count. Returns the serving cell."""
        r = self._check(rsrp)
        if serving is None:
            serving = int(np.argmax(r))
        elif not 0 <= serving < self.n_cells:
            raise ValueError(f"serving cell {serving} outside 0..{self.n_cells - 1}")
        self.serving = int(serving)
        self.timers_s[:] = 0.0
        self.n_handovers = 0
        return self.serving

    def update(self, rsrp: np.ndarray, dt_s: float) -> bool:
        """Advance by ``dt_s`` [s] with the new measurement ``rsrp`` (C,) [dBm].

        Returns True if the serving cell changed at this update."""
        if self.serving is None:
            raise RuntimeError("call reset() before update()")
        if dt_s < 0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s}")
        r = self._check(rsrp)
        p = self.serving
        entering = r - self.hysteresis_db > r[p] + self.offset_db
        entering[p] = False
        self.timers_s = np.where(entering, self.timers_s + dt_s, 0.0)
        ready = entering & (self.timers_s >= self.time_to_trigger_s - _EPS)
        if not ready.any():
            return False
        self.serving = int(np.argmax(np.where(ready, r, -np.inf)))
        self.timers_s[:] = 0.0
        self.n_handovers += 1
        return True

    def update_path(self, rsrp: np.ndarray, dt_s: np.ndarray) -> tuple[int, np.ndarray]:
        """`update` for every sample of a path, in order.

        Args:
            rsrp: (T, C) RSRP along the path [dBm].
            dt_s: (T,) time each sample stands for [s] (the interval before it).

        Returns:
            (number of handovers, (T,) serving cell after each sample). Equal to calling
            `update` T times; when no neighbour meets the entering condition anywhere on
            the path (the common case) it costs one vectorised comparison.
        """
        if self.serving is None:
            raise RuntimeError("call reset() before update_path()")
        r = np.asarray(rsrp, dtype=float)
        dt = np.asarray(dt_s, dtype=float).reshape(-1)
        if r.ndim != 2 or r.shape != (len(dt), self.n_cells) or not np.isfinite(r.sum()):
            raise ValueError(f"rsrp must be finite with shape ({len(dt)}, {self.n_cells}), "
                             f"got {r.shape}")
        if len(dt) and dt.min() < 0:
            raise ValueError(f"dt_s must be >= 0, got {dt.min()}")
        p = self.serving
        entering = r - self.hysteresis_db > r[:, p:p + 1] + self.offset_db
        entering[:, p] = False
        if not entering.any():
            self.timers_s[:] = 0.0
            return 0, np.full(len(r), p, dtype=int)
        serving = np.empty(len(r), dtype=int)
        before = self.n_handovers
        for k in range(len(r)):
            self.update(r[k], float(dt[k]))
            serving[k] = self.serving
        return self.n_handovers - before, serving

