"""benchmarks/matched_budgets.py: the same-K_max rows per budget, and what is left out."""

import json

import numpy as np
import pytest

from camp_mujoco.experiments.metrics import iqm_difference_ci


def _record(directory, label, seed, ret, k, episodes=2000):
    record = {"key": f"{label}-{seed}-{episodes}", "label": label, "method": "voda",
              "scenario": "thesis", "seed": seed, "episodes": episodes, "K": k, "wall_s": 1.0,
              "summary": {"mean_full_return": ret, "success_rate": 1.0 if ret > 0 else 0.0,
                          "mean_handovers": 1.0, "mean_rsrp_dbm": -80.0,
                          "collision_rate": 0.0, "mean_decisions": 50.0,
                          "mean_relative_path_length": 1.1, "mean_time_below_poor_s": 0.0}}
    runs = directory / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    (runs / f"{record['key']}.json").write_text(json.dumps(record))


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("matched_budgets")


def test_each_budget_is_its_learner_against_its_own_grid_on_the_same_seeds(script, tmp_path):
    voda100, grid100 = [110.0, 108.0, 112.0, 109.0], [-50.0, 20.0, 100.0, -90.0]
    for seed in range(4):
        _record(tmp_path, "voda_K100", seed, voda100[seed], 97)
        _record(tmp_path, "grid_K100", seed, grid100[seed], 100)
        _record(tmp_path, "grid_K121", seed, 200.0, 121)  # nearer in K: not the comparison
        _record(tmp_path, "voda_K81", seed, 100.0, 80)
        _record(tmp_path, "voda_K100", seed, 0.0, 97, episodes=400)  # another budget
    for seed in range(3):  # the 9 x 9 grid lacks seed 3: K = 81 is left out
        _record(tmp_path, "grid_K81", seed, 0.0, 81)
    md, png = tmp_path / "mb.md", tmp_path / "mb.png"
    script.main([str(tmp_path), "--episodes", "2000", "--out-md", str(md), "--out-png", str(png)])
    text = md.read_text()
    diff, low, high = iqm_difference_ci(np.array(voda100), np.array(grid100))
    assert f"| thesis | 100 | {diff:+.1f} [{low:+.1f}, {high:+.1f}]" in text
    assert "| thesis | 81 |" not in text and "| 121 |" not in text
    verdict = "ahead" if low > 0 else "behind" if high < 0 else "level"
    counts = {"ahead": 0, "level": 0, "behind": 0, verdict: 1}
    assert f"| 100 | {counts['ahead']} | {counts['level']} | {counts['behind']} |" in text
    assert png.stat().st_size > 0


def test_a_directory_without_matched_pairs_is_refused(script, tmp_path):
    _record(tmp_path, "grid_K100", 0, 1.0, 100)
    with pytest.raises(SystemExit, match="no voda_K<k> runs"):
        script.main([str(tmp_path)])
