"""Policy selection on validation starts: the run ends with the agent whose greedy policy
did best on starts that are not the evaluation starts.

With ``training.select_starts = n > 0`` the training loop evaluates the greedy policy every
``training.select_every`` episodes, and after the last episode, from ``n`` *validation*
starts. They are drawn like the evaluation starts (`evaluation.evaluation_starts`) but with
``training.select_seed``, which the config requires to differ from ``training.eval_seed``:
the choice never sees the numbers it is judged by (model selection on a validation set).
The agent of the best mean full return so far is kept in ``selected.npz`` (on a tie the
later one, which has learnt from more episodes). The run's final evaluation,
``agent.npz`` and ``final_eval.json`` are that agent's; ``checkpoint.npz`` keeps the last
agent, to resume or to continue training.

Why: a Q-table that has found the routes can lose them late, e.g. when replayed updates at
the step-size floor move a few rows (``benchmarks/results/replay_average_2000ep/``: a
dense_aisles seed at success 1.0 from episode 750 to 1750, 0.0 at 2000). Selection keeps
the table from before such a loss; it cannot help a seed that never reached the goal.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

from camp_mujoco.agents import CheckpointError, HybridQAgent
from camp_mujoco.experiments.evaluation import summarize
from camp_mujoco.files.atomic import atomic_path

__all__ = ["SELECTED", "PolicySelection"]

#: The selected agent's file in a run directory (`HybridQAgent.save` format).
SELECTED = "selected.npz"


class PolicySelection:
    """The best agent so far by mean full return on the validation starts.

    ``validate``: ``() -> list[EpisodeMetrics]``, the greedy policy of the live agent from
    the validation starts as it is when called (`training.curve_evaluation`). ``path``: where
    the selected agent is saved (atomically, whenever it changes). ``best_return`` [full
    return, mean over the validation starts], ``best_episode`` (training episodes done when
    it was saved; None before the first offer) and ``history`` (``[episode, return]`` of
    every offer) are the state a checkpoint stores (`to_json`, `resume`).
    """

    def __init__(self, path: str | Path, validate: Callable[[], list]):
        self.path = Path(path)
        self.validate = validate
        self.best_return: float | None = None
        self.best_episode: int | None = None
        self.history: list[list] = []

    def offer(self, agent: HybridQAgent, episode: int) -> float:
        """Validate ``agent`` after ``episode`` training episodes; keep it if it does at
        least as well as the selected one. Returns its validation return."""
        score = float(summarize(self.validate())["mean_full_return"])
        self.history.append([int(episode), score])
        if self.best_return is None or score >= self.best_return:
            with atomic_path(self.path) as tmp:
                agent.save(tmp)
            self.best_return, self.best_episode = score, int(episode)
        return score

    def selected(self) -> HybridQAgent | None:
        """The selected agent (None before the first offer)."""
        if self.best_episode is None:
            return None
        agent = HybridQAgent.load(self.path)
        if agent.episodes != self.best_episode:
            raise CheckpointError(f"{self.path}: holds an agent after {agent.episodes} "
                                  f"episodes, the selection state says {self.best_episode}")
        return agent

    def to_json(self) -> dict:
        return {"best_return": self.best_return, "best_episode": self.best_episode,
                "history": [list(h) for h in self.history]}

    @classmethod
    def resume(cls, path: str | Path, validate: Callable[[], list], state: dict | None,
               ckpt: str | Path) -> "PolicySelection":
        """The selection of a resumed run from its checkpoint's ``selection`` entry (None:
        a fresh one). A malformed entry, or one that names a selected agent whose file is
        missing, raises `CheckpointError` naming ``ckpt``."""
        selection = cls(path, validate)
        if state is None:
            return selection
        if not isinstance(state, dict) or set(state) != {"best_return", "best_episode", "history"}:
            raise CheckpointError(f"{ckpt}: training_state.selection must have the entries "
                                  f"best_return, best_episode, history; got {state!r}")
        history = state["history"]
        if not isinstance(history, list) or not all(
                isinstance(h, list) and len(h) == 2 and isinstance(h[0], int)
                and not isinstance(h[0], bool) and isinstance(h[1], (int, float))
                and math.isfinite(h[1]) for h in history):
            raise CheckpointError(f"{ckpt}: training_state.selection.history must be a list of "
                                  f"[episode, finite return] pairs; got {history!r}")
        best, episode = state["best_return"], state["best_episode"]
        if (best is None) != (episode is None) or (history and episode is None):
            raise CheckpointError(f"{ckpt}: training_state.selection: best_return {best!r} "
                                  f"and best_episode {episode!r} disagree with {len(history)} "
                                  "offers")
        if episode is not None:
            if [episode, best] not in history or best < max(h[1] for h in history):
                raise CheckpointError(f"{ckpt}: training_state.selection: episode {episode!r} "
                                      f"with return {best!r} is not the best of its history")
            if not selection.path.is_file():
                raise CheckpointError(f"{ckpt}: its selection names the agent after {episode} "
                                      f"episodes in {selection.path}, which does not exist")
        selection.best_return, selection.best_episode = best, episode
        selection.history = [list(h) for h in history]
        return selection
