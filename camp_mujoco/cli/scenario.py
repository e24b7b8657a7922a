"""``camp scenario list|show|render|build``: argparse definitions and implementations."""

from __future__ import annotations

import argparse

__all__ = ["add_scenario_parser"]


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
    from camp_mujoco.files.atomic import check_output_file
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


def add_scenario_parser(commands) -> argparse.ArgumentParser:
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
    return scenario
