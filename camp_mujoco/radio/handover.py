"""Stateful A3 handover decision along a path (3GPP TS 38.331 event A3, no L3 filter).

Rules, with ``p`` the serving cell and ``M`` the RSRP [dBm] passed to each ``update``:

* The *entering condition* for neighbour ``n != p`` is ``M_n - Hys > M_p + Off``
  (cell-individual offsets zero).
* Each neighbour has a timer: how long its condition has held, from the first sample where
  it was seen to hold. At every ``update(rsrp, dt_s)`` (a measurement ``dt_s`` after the
  previous one) the condition is evaluated on the given sample: where it holds and held at
  the previous sample the timer grows by ``dt_s``; where it holds for the first time the
  timer starts at 0; where it does not the timer stops (`NOT_HELD`). The condition must
  hold *continuously* for the whole time-to-trigger, measured between samples: with 40 ms
  samples and ``TTT = 40 ms`` it must hold at two consecutive samples (TS 38.331 5.5.4.1,
  "for the duration of timeToTrigger").
* When at least one timer reaches ``TTT`` (``timer >= TTT - 1e-9``) the UE hands over to the
  strongest of those neighbours, all timers stop and ``update`` returns True. With
  ``TTT = 0`` the handover happens at the first update where the condition holds.

Because a handover back needs ``M_p_old - Hys > M_n + Off`` the UE does not ping-pong while
the two cells differ by less than ``Hys + Off`` (the handover region of ``derived``).

`a3_quiet_patches` marks the parts of a bilinear radio map where, for a given serving cell,
no neighbour can meet the entering condition; along a path that stays there every update
only stops the timers, which `A3HandoverTracker.skip_quiet` does at once.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

__all__ = ["A3HandoverTracker", "a3_along_paths", "a3_quiet_patches", "QUIET_MARGIN_DB",
           "NOT_HELD"]

_EPS = 1e-9

#: Timer value [s] of a neighbour whose entering condition did not hold at the last sample
#: (a running timer is >= 0; finite, so that states with stopped timers compare equal).
NOT_HELD = -1.0

#: Safety margin [dB] of `a3_quiet_patches` against the rounding of the bilinear lookup and
#: of the entering comparison (both far below 1e-12 dB for RSRP magnitudes under 1000 dB).
QUIET_MARGIN_DB = 1e-6


def a3_quiet_patches(rsrp_dbm: np.ndarray, hysteresis_db: float, offset_db: float,
                     margin_db: float = QUIET_MARGIN_DB) -> np.ndarray:
    """Where the A3 entering condition cannot hold anywhere inside a bilinear patch.

    Args:
        rsrp_dbm: (C, ny, nx) RSRP at the cell centres of a grid [dBm].
        hysteresis_db, offset_db: Hys and Off [dB].
        margin_db: how far below ``Hys + Off`` the largest difference must stay [dB].

    Returns:
        (C, ny * nx) bool, ``[p, iy * nx + ix]`` True when, with ``p`` serving, every
        neighbour ``n`` has ``M_n - M_p < Hys + Off - margin_db`` at all four centres
        ``(iy..iy+1, ix..ix+1)``. A bilinear value is a convex combination of those four
        (the same weights for every cell), so ``M_n - Hys > M_p + Off`` is then false at
        every point of the patch. The last row and column (no patch starts there) are
        False.
    """
    r = np.asarray(rsrp_dbm, dtype=np.float64)
    n_cells, ny, nx = r.shape
    limit = float(hysteresis_db) + float(offset_db) - float(margin_db)
    quiet = np.zeros((n_cells, ny, nx), dtype=bool)
    for p in range(n_cells):
        worst = np.full((ny, nx), -np.inf)  # max over neighbours of M_n - M_p
        for n in range(n_cells):
            if n != p:
                np.maximum(worst, r[n] - r[p], out=worst)
        corners = np.maximum(np.maximum(worst[:-1, :-1], worst[:-1, 1:]),
                             np.maximum(worst[1:, :-1], worst[1:, 1:]))
        quiet[p, :-1, :-1] = corners < limit
    return quiet.reshape(n_cells, ny * nx)


def _a3_sample(row: list[float], dt: float, p: int, timers: list[float], hys: float,
               off: float, ready_s: float) -> int:
    """One sample of the A3 rule in plain Python floats (the IEEE operations of `update`):
    ``row`` the C RSRPs [dBm], ``dt`` [s] since the last sample, ``p`` the serving cell.
    Advances the timer (in ``timers``, a list of C floats, updated in place) of each
    neighbour meeting the entering condition and stops the others; returns the neighbour to
    hand over to (the strongest whose timer reached ``ready_s``; first of equal maxima), or
    -1. The caller resets the timers after a handover."""
    threshold = row[p] + off
    best, best_rsrp = -1, -math.inf
    for n, m_n in enumerate(row):
        if n != p and m_n - hys > threshold:
            timers[n] = timers[n] + dt if timers[n] >= 0.0 else 0.0
            if timers[n] >= ready_s and m_n > best_rsrp:  # first of equal maxima
                best, best_rsrp = n, m_n
        else:
            timers[n] = NOT_HELD
    return best


class A3HandoverTracker:
    """A3 event with hysteresis, offset and time-to-trigger, tracking the serving cell.

    Args:
        hysteresis_db: Hys [dB] (>= 0).
        offset_db: Off [dB].
        time_to_trigger_s: TTT [s] (>= 0).
        n_cells: number of cells C.

    Attributes:
        serving: index of the serving cell (None before ``reset``).
        timers_s: (C,) how long each neighbour's entering condition has held [s], from the
            first sample where it held; `NOT_HELD` where it did not hold at the last sample.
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
        self.timers_s = np.full(self.n_cells, NOT_HELD)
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
        self.timers_s[:] = NOT_HELD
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
        held = self.timers_s >= 0.0
        self.timers_s = np.where(entering, np.where(held, self.timers_s + dt_s, 0.0), NOT_HELD)
        ready = entering & (self.timers_s >= self.time_to_trigger_s - _EPS)
        if not ready.any():
            return False
        self.serving = int(np.argmax(np.where(ready, r, -np.inf)))
        self.timers_s[:] = NOT_HELD
        self.n_handovers += 1
        return True

    def update_path(self, rsrp: np.ndarray, dt_s: np.ndarray) -> tuple[int, np.ndarray]:
        """`update` for every sample of a path, in order.

        Args:
            rsrp: (T, C) RSRP along the path [dBm].
            dt_s: (T,) time since the previous sample [s] (the first: since the last update).

        Returns:
            (number of handovers, (T,) serving cell after each sample). Equal to calling
            `update` T times; when no neighbour meets the entering condition anywhere on
            the path (the common case) it costs one vectorised comparison, otherwise the
            samples from the first one where it holds run through a plain-float loop.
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
        held = entering.any(axis=1)
        if not held.any():
            self.timers_s[:] = NOT_HELD
            return 0, np.full(len(r), p, dtype=int)
        first = int(held.argmax())
        if first:  # every update before the first entering sample stops all timers
            self.timers_s[:] = NOT_HELD
        serving = np.empty(len(r), dtype=int)
        serving[:first] = p
        before = self.n_handovers
        self._update_rows(r[first:].tolist(), dt[first:].tolist(), serving[first:])
        return self.n_handovers - before, serving

    def update_paths(self, rsrp: np.ndarray, dt_s: np.ndarray, n_samples: np.ndarray,
                     serving: np.ndarray, timers_s: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """`update_path` of M independent paths, each from its own state, bit for bit.

        Args:
            rsrp: (C, M, S) RSRP along the paths [dBm]; path ``j`` uses its first
                ``n_samples[j]`` samples (the rest, padding, is ignored).
            dt_s: (M, S) time since the previous sample [s] (>= 0; the first: since the
                path's last update).
            n_samples: (M,) int valid samples of each path, 1..S.
            serving: (M,) int serving cell at each path's start.
            timers_s: (M, C) A3 timers [s] at each path's start (`NOT_HELD`: stopped).

        Returns:
            (handovers (M,) int, serving cell after each sample (M, S) int (the padding
            repeats the last), serving cell at the end (M,) int, timers at the end (M, C)
            [s]). Paths on which no neighbour meets the entering condition at any valid
            sample (the common case) cost one vectorised comparison for all of them; the
            others run `update_path`'s plain-float loop from their first entering sample.
            The tracker's own state is neither used nor changed.
        """
        r = np.asarray(rsrp, dtype=float)
        n_cells, m, s_len = r.shape
        dt = np.asarray(dt_s, dtype=float)
        k = np.asarray(n_samples).reshape(-1)
        p = np.asarray(serving).reshape(-1)
        t0 = np.asarray(timers_s, dtype=float)
        if n_cells != self.n_cells or dt.shape != (m, s_len) or k.shape != (m,) \
                or p.shape != (m,) or t0.shape != (m, n_cells):
            raise ValueError(f"update_paths: expected rsrp (C={self.n_cells}, M, S), dt_s "
                             f"(M, S), n_samples (M,), serving (M,), timers_s (M, C); got "
                             f"{r.shape}, {dt.shape}, {k.shape}, {p.shape}, {t0.shape}")
        k_list, p_list = k.tolist(), p.tolist()  # Python ints: cheap checks and loop
        if m and (min(k_list) < 1 or max(k_list) > s_len or min(p_list) < 0
                  or max(p_list) >= n_cells):
            raise ValueError(f"update_paths: n_samples must be in 1..{s_len} and serving in "
                             f"0..{n_cells - 1}, got {k!r} and {p!r}")
        if m and (not np.isfinite(r.sum()) or dt.min() < 0):
            raise ValueError("update_paths: rsrp must be finite and dt_s >= 0")
        # (C, M, S): with cell c serving, does some neighbour meet the entering condition at
        # the sample (the tracker's own expression, evaluated for every possible c at once:
        # [serving c, neighbour n]; the padding beyond a path's samples is never read)
        cells = np.arange(n_cells)
        entering = (r - self.hysteresis_db)[None] > (r + self.offset_db)[:, None]
        entering[cells, cells] = False
        any_entering = entering.any(axis=1)
        after = np.empty((m, s_len), dtype=int)
        after[:] = p[:, None]
        handovers, end_serving = [0] * m, list(p_list)
        timers = np.full((m, n_cells), NOT_HELD)
        # the paths where a neighbour enters at a valid sample with the start's cell serving
        held = any_entering[p, np.arange(m)]
        held &= np.arange(s_len) < k[:, None]
        for j in held.any(axis=1).nonzero()[0].tolist():  # the others: the timers stop
            kj = k_list[j]
            # the entering samples of each serving cell: one nonzero, ordered by cell
            by_cell, samples = (v.tolist() for v in any_entering[:, j, :kj].nonzero())
            ends = [bisect.bisect_left(by_cell, c) for c in range(n_cells + 1)]
            entering_rows = [samples[ends[c]:ends[c + 1]] for c in range(n_cells)]
            path, handovers[j], end_serving[j], timers[j] = self._update_sparse(
                r[:, j, :kj], dt[j, :kj], entering_rows, p_list[j], t0[j].tolist())
            after[j, :kj] = path
            after[j, kj:] = path[-1]
        return (np.array(handovers, dtype=int), after, np.array(end_serving, dtype=p.dtype),
                timers)

    def _update_sparse(self, rsrp: np.ndarray, dts: np.ndarray,
                       entering_rows: list[list[int]], serving: int, timers: list[float]
                       ) -> tuple[list[int], int, int, list[float]]:
        """`_update_rows` over the samples ``rsrp`` (C, T) [dBm] and ``dts`` (T,) [s] from
        the serving cell ``serving`` and the C timers ``timers`` [s], visiting only the
        samples where, with the serving cell of that moment, some neighbour meets the
        entering condition (``entering_rows[c]``: their indices, ascending, with cell c
        serving), each as Python floats; every other sample stops all timers and changes
        nothing else, which is done for a whole run at once. Returns (serving cell after
        each sample (T ints), handovers, serving cell and timers at the end); the
        tracker's own state is not used."""
        hys, off = self.hysteresis_db, self.offset_db
        ready_s = self.time_to_trigger_s - _EPS
        n_cells = len(entering_rows)
        stopped = [NOT_HELD] * n_cells
        p, handovers = serving, 0
        rows, dts = rsrp.T.tolist(), dts.tolist()  # (T, C) and (T,) Python floats
        k, n_rows = 0, len(dts)
        path = [p] * n_rows
        while k < n_rows:
            ahead = entering_rows[p]
            i = bisect.bisect_left(ahead, k)
            nxt = ahead[i] if i < len(ahead) else n_rows
            if nxt > k:  # rows k .. nxt - 1: nobody enters, every timer stops
                timers = list(stopped)
                path[k:nxt] = [p] * (nxt - k)
                if nxt == n_rows:
                    break
            best = _a3_sample(rows[nxt], dts[nxt], p, timers, hys, off, ready_s)
            if best >= 0:
                p = best
                timers = list(stopped)
                handovers += 1
            path[nxt] = p
            k = nxt + 1
        return path, handovers, p, timers

    def _update_rows(self, rows: list[list[float]], dts: list[float],
                     serving_out: np.ndarray) -> None:
        """`update` for each row of ``rows`` (C floats [dBm]) and ``dts`` [s], in plain
        Python floats (the same IEEE operations, without numpy's per-call cost for a few
        cells); writes the serving cell after each row into ``serving_out``."""
        hys, off = self.hysteresis_db, self.offset_db
        ready_s = self.time_to_trigger_s - _EPS
        timers = self.timers_s.tolist()
        p = self.serving
        for k, (row, dt) in enumerate(zip(rows, dts)):
            best = _a3_sample(row, dt, p, timers, hys, off, ready_s)
            if best >= 0:
                p = best
                timers = [NOT_HELD] * len(row)
                self.n_handovers += 1
            serving_out[k] = p
        self.serving = p
        self.timers_s = np.array(timers)

    def skip_quiet(self) -> None:
        """`update_path` over samples on which no neighbour meets the entering condition
        (the caller has proven it, e.g. with `a3_quiet_patches`): every timer stops, the
        serving cell stays, no handover. O(1) whatever the number of samples."""
        if self.serving is None:
            raise RuntimeError("call reset() before skip_quiet()")
        self.timers_s[:] = NOT_HELD


def a3_along_paths(rsrp: np.ndarray, serving: int, live: np.ndarray, dt: np.ndarray,
                   hysteresis_db: float, offset_db: float, time_to_trigger_s: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The A3 rule of `A3HandoverTracker` along many paths at once, timers starting at zero.

    Args:
        rsrp: (C, N, S) RSRP of every cell at the S samples of N paths [dBm].
        serving: serving cell at the start of every path.
        live: (N, S) samples that exist (a path cut short ends early).
        dt: (S,) time each sample stands for [s].

    Returns:
        (handovers (N,), serving cell after each sample (N, S)).

    The entering condition of each neighbour is evaluated at every sample. With a constant
    ``dt`` a timer reaches the time-to-trigger at sample k exactly when the condition held
    at the last L samples (L the samples the tracker's timer needs), which a running count
    gives; otherwise the timer is the time since the last sample where the condition
    failed. The first sample where any timer is ready hands over to the strongest ready
    neighbour and resets every timer; the loop repeats on the paths that handed over.
    """
    n_cells, n, s_len = rsrp.shape
    k = np.arange(s_len)
    dt = np.asarray(dt, dtype=float)
    cum = np.cumsum(dt)
    cum0 = np.concatenate([[0.0], cum])
    steady = s_len < 2 or np.ptp(dt) <= 1e-12
    need = int(np.searchsorted(cum - cum[:1], time_to_trigger_s - _EPS)) + 1  # samples from a reset
    after = np.full((n, s_len), serving, dtype=np.int64)
    handovers = np.zeros(n, dtype=np.int64)
    if n_cells < 2 or n == 0 or (steady and need > s_len):
        return handovers, after
    rows = np.arange(n)
    sub = rsrp
    current = np.full(n, serving, dtype=np.int64)
    start = np.zeros(n, dtype=np.int64)
    first_pass = True
    while rows.size:
        m = rows.size
        ar = np.arange(m)
        rp = sub[serving] if first_pass else sub[current, ar]  # (m, S)
        entering = sub - hysteresis_db > rp + offset_db  # the tracker's own expression
        if first_pass:
            entering[serving] = False
        else:
            entering[current, ar] = False
        mask = live[rows]
        if not first_pass:
            mask = mask & (k[None, :] >= start[:, None])
        entering &= mask
        has = entering.any(axis=(0, 2))
        if not has.all():
            if not has.any():
                break
            rows, sub, entering, current = rows[has], sub[:, has], entering[:, has], current[has]
            m = rows.size
            ar = np.arange(m)
        if steady:
            # held on [k - need + 1, k] <=> the running count grew by `need` over it (a run
            # cannot start before the last reset: entering is False before `start`)
            run = np.cumsum(entering, axis=2, dtype=np.int32)
            fire = np.zeros(entering.shape, dtype=bool)
            fire[:, :, need - 1] = run[:, :, need - 1] == need
            if need < s_len:
                fire[:, :, need:] = (run[:, :, need:] - run[:, :, :-need]) == need
        else:
            last_off = np.maximum.accumulate(np.where(entering, -1, k), axis=2)
            held_s = cum0[k + 1] - cum0[np.minimum(last_off + 2, k + 1)]  # since first held
            fire = entering & (held_s >= time_to_trigger_s - _EPS)
        fire_any = fire.any(axis=0)  # (m, S)
        fired = fire_any.any(axis=1)
        if not fired.any():
            break
        rows, sub, fire, fire_any = rows[fired], sub[:, fired], fire[:, fired], fire_any[fired]
        m = rows.size
        ar = np.arange(m)
        first = fire_any.argmax(axis=1)
        ready = fire[:, ar, first]  # (C, m)
        best = np.argmax(np.where(ready, sub[:, ar, first], -np.inf), axis=0)
        handovers[rows] += 1
        after[rows] = np.where(k[None, :] >= first[:, None], best[:, None], after[rows])
        current = best
        start = first + 1
        first_pass = False
    return handovers, after
