"""The ``camp`` command.

    camp run [--scenario NAME|PATH] [--out DIR] [--episodes N] [--seed S] [--no-mujoco]
             [--quick]                              the main job: Q-ODA vs grid, A*, oracle
    camp benchmark [--scenarios ...] [--methods ...] [--seeds N] ...   the grid-vs-ODA sweep
    camp train / camp eval                          one learner run / evaluate a checkpoint
    camp video / camp record                        a rollout as a video / an MCAP log
    camp scenario list                              shipped scenarios, one line each
    camp scenario show NAME|PATH                    summary of layout and radio map
    camp scenario render NAME|PATH -o FILE.png      heatmap picture of the scenario
    camp scenario build [NAME|PATH ...] [--all]     regenerate the stored radio maps

Errors in user input (a malformed scenario or config, an unknown method, an unreadable
checkpoint, a missing file) print one line naming the file and field and exit with status
2; anything else is a bug and shows its traceback.
"""

from __future__ import annotations

import argparse

from camp_mujoco._version import __version__
from camp_mujoco.cli.guard import run_guarded

__all__ = ["main", "build_parser", "run_guarded"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="camp", description="Communication-aware motion planning in a MuJoCo warehouse.")
    parser.add_argument("--version", action="version", version=f"camp-mujoco {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from camp_mujoco.cli.run import add_run_parser

    add_run_parser(commands)

    from camp_mujoco.cli.scenario import add_scenario_parser

    add_scenario_parser(commands)

    from camp_mujoco.cli.benchmark import add_benchmark_parser
    from camp_mujoco.cli.train import add_eval_parser, add_train_parser

    add_train_parser(commands)
    add_eval_parser(commands)
    add_benchmark_parser(commands)

    from camp_mujoco.cli.recording import add_record_parser, add_video_parser

    add_video_parser(commands)
    add_record_parser(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``camp`` console script; returns the exit status."""
    return run_guarded(build_parser().parse_args(argv))
