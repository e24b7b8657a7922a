"""The camp command: scenario list/show/render/build, help of every command (the main
job itself runs end to end in tests/experiments/test_main_job.py)."""

import argparse
import subprocess
import sys

import cv2
import numpy as np
import pytest

from camp_mujoco.cli import build_parser, main
from camp_mujoco.radio.io import load_radio_map
from camp_mujoco.scenario import load_scenario


def test_scenario_list(capsys):
    assert main(["scenario", "list"]) == 0
    out = capsys.readouterr().out
    for name in ("thesis", "open_hall", "dense_aisles", "long_hall", "dead_zone", "three_cell"):
        assert name in out
    assert "* thesis" in out


def test_scenario_show_reports_summary(capsys):
    assert main(["scenario", "show", "dead_zone"]) == 0
    out = capsys.readouterr().out
    for key in ("hall_m", "cells", "rsrp_p5_dbm", "rsrp_p50_dbm", "rsrp_p95_dbm",
                "handover_area_share", "share_below_minus100_dbm"):
        assert key in out
    summary = load_scenario("dead_zone").radio_map.summary()
    assert f"{summary['rsrp_p50_dbm']:.3f}".rstrip("0") in out


def test_scenario_render_writes_png(tmp_path, capsys):
    out = tmp_path / "map.png"
    assert main(["scenario", "render", "three_cell", "-o", str(out)]) == 0
    image = cv2.imread(str(out))
    assert image is not None and image.shape[0] > 400 and image.shape[1] > 400
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 100  # a heatmap, not a blank


def test_scenario_build_from_a_user_file(tmp_path, capsys):
    src = load_scenario("open_hall").path
    user = tmp_path / "mine.toml"
    user.write_text(src.read_text())
    assert main(["scenario", "build", str(user)]) == 0
    stored = load_radio_map(tmp_path / "mine.radio.npz")
    assert stored.metadata["scenario_hash"] == load_scenario(user).hash


def test_bad_scenario_is_one_line_error_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(load_scenario("open_hall").path.read_text().replace("radius = 0.6",
                                                                       "radius = 0"))
    assert main(["scenario", "show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "robot.radius" in err and str(bad) in err and "Traceback" not in err


def test_unwritable_render_output_is_clear_error(tmp_path, capsys):
    assert main(["scenario", "render", "thesis", "-o", str(tmp_path / "no" / "x.png")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_console_script_entry_point(tmp_path):
    result = subprocess.run([sys.executable, "-m", "camp_mujoco", "run", "--help"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "--quick" in result.stdout and "--no-mujoco" in result.stdout


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for command in ("run", "benchmark", "train", "eval", "scenario", "video", "record"):
        assert command in out


def _subparser(name):
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return commands.choices[name]


@pytest.mark.parametrize("command", ["run", "benchmark", "train", "eval", "video", "record"])
def test_help_documents_every_option(command, capsys):
    sub = _subparser(command)
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    options = [a for a in sub._actions if a.option_strings and a.dest != "help"]
    assert options
    for action in options:
        assert action.help and action.help.strip(), action.option_strings
        assert any(o in text for o in action.option_strings), action.option_strings
    if command in ("run", "benchmark"):
        for flag in {"run": ["--scenario", "--out", "--episodes", "--seed", "--no-mujoco",
                             "--quick"],
                     "benchmark": ["--scenarios", "--methods", "--seeds", "--episodes",
                                   "--eval-starts", "--reward-variants", "--executor", "--backend",
                                   "--workers", "--out", "--set"]}[command]:
            assert flag in text


def test_benchmark_backend_is_a_deprecated_name_of_executor(tmp_path, capsys):
    """``camp benchmark --backend`` (the executor) still works, says it is deprecated, and
    the command line written to the results uses --executor; ``camp record --backend`` is
    the simulator."""
    parser = build_parser()
    args = parser.parse_args(["benchmark", "--backend", "serial"])
    assert args.executor == "serial" and args.deprecated_backend
    args = parser.parse_args(["benchmark", "--executor", "ray"])
    assert args.executor == "ray" and not args.deprecated_backend
    assert parser.parse_args(["benchmark"]).executor == "process"
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "--backend", "mujoco"])  # not an executor
    assert parser.parse_args(["record", "--planner", "astar", "--backend",
                              "kinematic"]).backend == "kinematic"
    capsys.readouterr()
    out = tmp_path / "bench"
    assert main(["benchmark", "--scenarios", "open_hall", "--methods", "astar", "--seeds", "1",
                 "--backend", "serial", "--report-only", "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert "--backend is deprecated" in err[0] and "use --executor" in err[0]
    assert err[1].startswith("camp: error: --report-only")
