"""Exploring starts: training episodes that begin where exploration has barely been.

Go-Explore's "first return, then explore" (Ecoffet et al. 2021, with simulator resets):
the training loop keeps an archive of the positions its training episodes have visited,
binned into square cells of ``cell_m`` metres, and with probability
``training.explore_starts`` a training episode starts from one of them instead of the
scenario's start region. A cell is chosen with probability proportional to
``1 / sqrt(1 + n_c)`` (``n_c``: decisions that ended in it so far), so rarely visited cells,
the frontier of what has been explored, are chosen far more often than the start region.
With ``training.explore_until = n > 0`` only episodes before n may start so (Go-Explore's
two phases: explore, then learn from the start region alone).
The episode starts at the cell's first visited position (a pose the robot has actually
been in) with a uniform heading. A decision's collision test (the kinematic backend's
grid cells) is coarser than a reset's (the exact disc), so a visited position can still
be refused as a start; the training loop then `forget`s it (the cell's next visit gives
it a new position) and that episode starts in the start region.

What it uses: only positions the robot itself has reached; no map, no radio. What it
changes: the training start distribution only. Evaluation always starts from the fixed
evaluation starts. Why: a route that first leads away from the goal (out of a room whose
door faces away, around the end of a long wall) is found by epsilon-greedy exploration
from the start region only by a long run of lucky random headings, and every failed
attempt ends in the start region again; from a frontier start one lucky heading is
enough, and the values then carry back to the start region by ordinary Q-learning.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["StartArchive"]


class StartArchive:
    """Visited positions binned into cells of ``cell_m`` [m], with visit counts.

    Cells are kept in the order they were first visited (sampling is reproducible from
    the generator alone); each keeps its count and its first position (x, y) [m] not
    forgotten since; only cells with a position are drawn.
    """

    def __init__(self, cell_m: float):
        if not (isinstance(cell_m, (int, float)) and math.isfinite(cell_m) and cell_m > 0):
            raise ValueError(f"cell_m must be a finite number > 0, got {cell_m!r}")
        self.cell_m = float(cell_m)
        self._cells: dict[tuple[int, int], list] = {}  # (i, j) -> [count, x, y]

    def __len__(self) -> int:
        return len(self._cells)

    def add(self, x: float, y: float) -> None:
        """Count a visit of position (x, y) [m]."""
        key = (math.floor(x / self.cell_m), math.floor(y / self.cell_m))
        cell = self._cells.get(key)
        if cell is None:
            self._cells[key] = [1, float(x), float(y)]
        else:
            cell[0] += 1
            if cell[1] is None:
                cell[1], cell[2] = float(x), float(y)

    def forget(self, x: float, y: float) -> None:
        """Drop the position of the cell containing (x, y) [m] (a refused start); its count
        stays, and its next visit gives it a new position."""
        cell = self._cells.get((math.floor(x / self.cell_m), math.floor(y / self.cell_m)))
        if cell is not None:
            cell[1] = cell[2] = None

    def _drawable(self) -> list[list]:
        return [c for c in self._cells.values() if c[1] is not None]

    @property
    def n_positions(self) -> int:
        """Cells that have a position, i.e. that `sample` can draw."""
        return sum(c[1] is not None for c in self._cells.values())

    @staticmethod
    def _weights(cells: list[list]) -> np.ndarray:
        counts = np.fromiter((c[0] for c in cells), dtype=float, count=len(cells))
        w = 1.0 / np.sqrt(1.0 + counts)
        return w / w.sum()

    def weights(self) -> np.ndarray:
        """Selection probabilities (cells with a position,) in first-visit order:
        ``1 / sqrt(1 + n_c)``, normalised."""
        return self._weights(self._drawable())

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """A start (x, y, yaw) [m, m, rad]: a cell drawn by `weights`, its first position,
        a uniform heading in [-pi, pi). Raises ``ValueError`` when no cell has a position."""
        cells = self._drawable()
        if not cells:
            raise ValueError("the start archive is empty")
        _, x, y = cells[int(rng.choice(len(cells), p=self._weights(cells)))]
        return x, y, float(rng.uniform(-math.pi, math.pi))

    def to_json(self) -> dict:
        """The archive as JSON: ``{"cell_m": c, "cells": [[i, j, count, x, y], ...]}`` (x, y
        null for a forgotten position)."""
        return {"cell_m": self.cell_m,
                "cells": [[i, j, n, x, y] for (i, j), (n, x, y) in self._cells.items()]}

    @classmethod
    def from_json(cls, data) -> "StartArchive":
        """The archive `to_json` wrote; ``ValueError`` naming the entry if it is malformed."""
        if not isinstance(data, dict) or set(data) != {"cell_m", "cells"}:
            raise ValueError(f"start archive must be an object with cell_m and cells, got {data!r:.80}")
        archive = cls(data["cell_m"])
        if not isinstance(data["cells"], list):
            raise ValueError("start archive cells must be a list")
        for row in data["cells"]:
            ok = (isinstance(row, list) and len(row) == 5
                  and all(isinstance(v, int) and not isinstance(v, bool) for v in row[:3])
                  and row[2] >= 1 and (row[3:] == [None, None] or all(
                      isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                      for v in row[3:])))
            if not ok:
                raise ValueError(f"start archive cell must be [i, j, count >= 1, x, y], got {row!r}")
            i, j, n, x, y = row
            if (i, j) in archive._cells:
                raise ValueError(f"start archive cell ({i}, {j}) appears twice")
            if x is not None and (math.floor(x / archive.cell_m),
                                  math.floor(y / archive.cell_m)) != (i, j):
                raise ValueError(f"start archive cell {row!r}: position is not in cell ({i}, {j})")
            archive._cells[(i, j)] = [n, None if x is None else float(x),
                                      None if y is None else float(y)]
        return archive
