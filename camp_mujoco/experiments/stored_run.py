"""A finished ``camp train`` run read back for analysis (nothing is trained).

Scripts that re-evaluate a stored agent another way (`benchmarks/soft_greedy.py`,
`return_avoiding.py`, `aggregate_planning.py`) open it with `open_run` and first check
that its greedy policy still scores what the run stored (`check_reproduces`), so a table
never mixes a run with another env, scenario or code than the one that trained it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camp_mujoco.agents import HybridQAgent
from camp_mujoco.experiments.config import RunConfig, config_from_dict
from camp_mujoco.experiments.training import FINAL_AGENT, load_checkpoint

__all__ = ["StoredRun", "StoredRunMismatch", "open_run", "check_reproduces"]


class StoredRunMismatch(ValueError):
    """The stored agent no longer scores what its run recorded."""


@dataclass
class StoredRun:
    """``path``: the run directory; ``agent``: its final agent; ``config``: the resolved
    config it trained with; ``starts``: its evaluation starts (x, y, yaw); ``stored_return``:
    the final mean full return it recorded."""

    path: Path
    agent: HybridQAgent
    config: RunConfig
    starts: list[tuple[float, float, float]]
    stored_return: float


def open_run(run: str | Path) -> StoredRun:
    """The final agent, config, evaluation starts and stored return of run directory ``run``."""
    run = Path(run)
    agent, state = load_checkpoint(run / FINAL_AGENT)
    config = config_from_dict(state["config"], source=f"{run / FINAL_AGENT} (training_state)")
    stored = json.loads((run / "final_eval.json").read_text())["summary"]["mean_full_return"]
    return StoredRun(run, agent, config, [tuple(s) for s in state["eval_starts"]], stored)


def check_reproduces(run: StoredRun, mean_full_return: float) -> None:
    """Raise `StoredRunMismatch` unless ``mean_full_return`` (the greedy policy's, just
    measured) equals the run's stored one (to 1e-9)."""
    if not np.isclose(mean_full_return, run.stored_return, rtol=0, atol=1e-9):
        raise StoredRunMismatch(
            f"{run.path}: the greedy policy returns {mean_full_return!r}, the run stored "
            f"{run.stored_return!r}: another env, scenario or code than the run's")
