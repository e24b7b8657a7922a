"""Provenance of result files: the machine line, and how a benchmark script ends."""

import os

from camp_mujoco.experiments.provenance import emit_report, machine_line


def test_machine_line_names_the_cores_and_packages():
    line = machine_line()
    assert f"{os.cpu_count()} logical cores" in line
    assert all(name in line for name in ("Python", "numpy", "mujoco", "gymnasium"))


def test_emit_report_prints_and_writes_only_when_asked(tmp_path, capsys):
    assert emit_report(["# Title", "", "| a |"]) == 0
    assert capsys.readouterr().out == "# Title\n\n| a |\n\n"
    out = tmp_path / "r.md"
    assert emit_report(["x"], out) == 0
    assert out.read_text() == "x\n"
    assert not list(tmp_path.glob(".*"))  # the atomic write left no temporary file
