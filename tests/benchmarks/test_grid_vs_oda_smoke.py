"""The comparison benchmark runs end to end at a tiny budget and resumes."""

import csv
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "grid_vs_oda.py"
ARGS = ["--scenarios", "open_hall", "--methods", "grid_K49,oda,astar", "--seeds", "2",
        "--episodes", "2", "--eval-starts", "2", "--executor", "serial"]


def test_tiny_benchmark_writes_tables_and_figures_and_resumes(tmp_path):
    out = tmp_path / "gvo"
    run = subprocess.run([sys.executable, str(SCRIPT), *ARGS, "--out", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "5 runs computed, 0 reused" in run.stdout
    table = (out / "results.md").read_text()
    for method in ("grid_K49", "oda", "astar"):
        assert f"| open_hall | {method} |" in table
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 5 and {r["seed"] for r in rows} == {"0", "1"}
    for name in ("curves_open_hall.png", "trajectories_open_hall.png",
                 "oda_voronoi_open_hall.png", "oda_K_open_hall.png"):
        assert (out / name).stat().st_size > 5000
    again = subprocess.run([sys.executable, str(SCRIPT), *ARGS, "--out", str(out),
                            "--no-figures"], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert "0 runs computed, 5 reused" in again.stdout


def test_unknown_method_is_a_usage_error(tmp_path):
    run = subprocess.run([sys.executable, str(SCRIPT), "--methods", "sac", "--out",
                          str(tmp_path)], capture_output=True, text=True)
    assert run.returncode == 2 and "unknown methods" in run.stderr
