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
import sys

from camp_mujoco import __version__

__all__ = ["main", "build_parser", "run_guarded"]


def _scenario_summary(scenario) -> dict:
    layout = scenario.layout
    summary = {
        "name": scenario.name,
        "description": scenario.description,
        "file": str(scenario.path),
        "hall_m": f"{layout.width:g} x {layout.depth:g}",
        "grid": f"{layout.shape[1]} x {layout.shape[0]} cells of {layout.resolution:g} m",
        "obstacles": len(layout.obstacles),
        "free_area_share": round(float(1.0 - layout.occupancy(inflate=True).mean()), 3),
        "cells": ", ".join(s.name for s in scenario.base_stations),
        "radio_model": scenario.radio_config.model,
    }
    summary.update(scenario.radio_map.summary())
    return summary


def _format(value) -> str:
    if isinstance(value, float):
        text = f"{value:.3f}".rstrip("0").rstrip(".")
        return "0" if text == "-0" else text
    if isinstance(value, (tuple, list)):
        return ", ".join(_format(v) for v in value)
    return str(value)


def _print_summary(summary: dict) -> None:
    width = max(len(k) for k in summary)
    for key, value in summary.items():
        print(f"{key:<{width}}  {_format(value)}")


def _cmd_scenario_list(args) -> int:
    from camp_mujoco.scenario import DEFAULT_SCENARIO, list_scenarios, load_scenario

    for name in list_scenarios():
        marker = "*" if name == DEFAULT_SCENARIO else " "
        print(f"{marker} {name:<14} {load_scenario(name).description}")
    print("(* default)")
    return 0


def _cmd_scenario_show(args) -> int:
    from camp_mujoco.scenario import load_scenario

    _print_summary(_scenario_summary(load_scenario(args.scenario)))
    return 0


def _cmd_scenario_render(args) -> int:
    from camp_mujoco.io.atomic import check_output_file
    from camp_mujoco.scenario import load_scenario
    from camp_mujoco.viz.map_view import render_scenario_png

    check_output_file(args.output, (".png",))
    scenario = load_scenario(args.scenario)
    image = render_scenario_png(scenario, args.output)
    print(f"wrote {args.output} ({image.shape[1]} x {image.shape[0]} px)")
    return 0


def _cmd_scenario_build(args) -> int:
    from camp_mujoco.radio.io import save_radio_map
    from camp_mujoco.scenario import list_scenarios, load_scenario

    names = list_scenarios() if args.all or not args.scenarios else args.scenarios
    for name in names:
        scenario = load_scenario(name)
        save_radio_map(scenario.build_radio_map(), scenario.radio_map_path)
        print(f"wrote {scenario.radio_map_path}")
    return 0


def _cmd_run(args) -> int:
    from camp_mujoco.experiments.report import cmd_run

    return cmd_run(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="camp", description="Communication-aware motion planning in a MuJoCo warehouse.")
    parser.add_argument("--version", action="version", version=f"camp-mujoco {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from camp_mujoco.experiments.report import add_run_parser

    add_run_parser(commands, func=_cmd_run)

    scenario = commands.add_parser("scenario", help="inspect and render scenarios")
    sub = scenario.add_subparsers(dest="scenario_command", required=True, metavar="ACTION")
    lst = sub.add_parser("list", help="list the shipped scenarios")
    lst.set_defaults(func=_cmd_scenario_list)
    show = sub.add_parser("show", help="print a scenario's summary (size, cells, RSRP "
                                       "percentiles, handover and coverage shares)")
    show.add_argument("scenario", help="shipped scenario name or path to a TOML file")
    show.set_defaults(func=_cmd_scenario_show)
    render = sub.add_parser("render", help="write a PNG of the scenario's RSRP heatmap")
    render.add_argument("scenario", help="shipped scenario name or path to a TOML file")
    render.add_argument("-o", "--output", required=True, help="PNG file to write")
    render.set_defaults(func=_cmd_scenario_render)
    build = sub.add_parser("build", help="regenerate stored radio maps (<name>.radio.npz "
                                         "beside each TOML file)")
    build.add_argument("scenarios", nargs="*", help="names or TOML paths (default: all shipped)")
    build.add_argument("--all", action="store_true", help="every shipped scenario")
    build.set_defaults(func=_cmd_scenario_build)

    from camp_mujoco.experiments.benchmark import add_benchmark_parser
    from camp_mujoco.experiments.commands import add_eval_parser, add_train_parser

    add_train_parser(commands)
    add_eval_parser(commands)
    add_benchmark_parser(commands)

    from camp_mujoco.io.commands import add_record_parser, add_video_parser

    add_video_parser(commands)
    add_record_parser(commands)
    return parser


def _error(exc: BaseException) -> None:
    text = " ".join(str(exc).split())  # one line, whatever the message
    print(f"camp: error: {text}", file=sys.stderr)


def run_guarded(args) -> int:
    """Run ``args.func(args)``; user errors become one line on stderr and status 2."""
    from camp_mujoco.scenario import ScenarioError

    try:
        return args.func(args)
    except (ScenarioError, FileNotFoundError, NotADirectoryError, IsADirectoryError) as exc:
        _error(exc)
        return 2
    except ValueError as exc:
        # ConfigError, CheckpointError, SweepError, RadioMapError and the other input errors
        # of the library are ValueErrors with a message naming the file and field.
        if type(exc).__module__.startswith("camp_mujoco"):
            _error(exc)
            return 2
        raise
    except OSError as exc:  # e.g. a disk that filled up or a path made unwritable meanwhile
        _error(exc)
        return 2
    except KeyboardInterrupt:
        print("camp: interrupted (finished runs are kept; re-run the command to resume)",
              file=sys.stderr)
        return 130


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``camp`` console script; returns the exit status."""
    return run_guarded(build_parser().parse_args(argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
