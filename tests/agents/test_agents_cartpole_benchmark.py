"""Smoke test: the CartPole VQ study runs end to end at a tiny budget and writes its files."""

import csv
import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "cartpole_vq.py"


def _load():
    spec = importlib.util.spec_from_file_location("cartpole_vq", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_cartpole_study_tiny_budget(tmp_path):
    mod = _load()
    argv = ["--episodes", "4", "--seeds", "2", "--eval-every", "2", "--eval-episodes", "1",
            "--final-episodes", "2", "--configs", "grid_K96,oda_K16,som_K16", "--out-dir", str(tmp_path)]
    assert mod.main(argv) == 0
    rows = list(csv.DictReader((tmp_path / "cartpole_vq.csv").open()))
    assert [(r["config"], r["seed"], r["seed_set"]) for r in rows] == [
        ("grid_K96", "100", "reported"), ("grid_K96", "101", "reported"), ("som_K16", "100", "reported"),
        ("som_K16", "101", "reported"), ("oda_K16", "100", "reported"), ("oda_K16", "101", "reported")]
    assert all(1 <= float(r["final_mean_length"]) <= 500 for r in rows)
    assert all(r["final_K"] == "96" for r in rows[:2])
    # ODA rows log one "episode:samples:T:K" entry per finished annealing level
    levels = rows[4]["levels"].split()
    assert levels and all(len(e.split(":")) == 4 for e in levels)
    assert float(levels[0].split(":")[2]) == 9.0  # the first level runs at T_max
    assert len(rows[4]["K_curve"].split()) == 2 and rows[0]["levels"] == ""
    md = (tmp_path / "cartpole_vq.md").read_text()
    assert "python benchmarks/cartpole_vq.py --episodes 4 --seeds 2" in md
    assert "| grid_K96 | grid |" in md and "| 100-101 |" in md
    assert (tmp_path / "cartpole_vq.png").stat().st_size > 1000
    assert not list(tmp_path.glob(".*tmp*"))  # no temporary files left behind
