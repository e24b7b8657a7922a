"""benchmarks/compare_runs.py: which runs are paired, the numbers, and what is refused."""

import json

import numpy as np
import pytest

from camp_mujoco.experiments.metrics import iqm_difference_ci

TRAINING = ["training.episodes=20", "training.eval_every=2", "training.eval_starts=10"]


def _record(directory, label, seed, ret, *, n_envs=1, scenario="thesis", episodes=20,
            overrides=TRAINING, method=None):
    record = {"key": f"{scenario}-{label}-{seed}-{n_envs}", "label": label, "method": method or label,
              "scenario": scenario, "seed": seed, "episodes": episodes,
              "overrides": list(overrides), "wall_s": 1.0 + seed,
              "summary": {"mean_full_return": ret, "success_rate": 1.0 if ret > 0 else 0.0,
                          "mean_handovers": 1.0, "mean_rsrp_dbm": -80.0}}
    if n_envs > 1:
        record["n_envs"] = n_envs
    runs = directory / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    (runs / f"{record['key']}.json").write_text(json.dumps(record))
    return record


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("compare_runs")


def test_labels_difference_is_the_metrics_ci_and_unpaired_rows_are_skipped(script, tmp_path):
    a = [100.0, 90.0, 110.0, -50.0]
    b = [105.0, 95.0, 112.0, 100.0]
    for seed, (ra, rb) in enumerate(zip(a, b)):
        _record(tmp_path, "grid_K121", seed, ra)
        _record(tmp_path, "voda_cell", seed, rb)
        _record(tmp_path, "grid_K121", seed, ra, scenario="dead_zone")
    _record(tmp_path, "voda_cell", 0, 1.0, scenario="dead_zone")  # one seed only
    _record(tmp_path, "oracle", 0, 120.0, method="oracle")  # planners are not learners
    out = tmp_path / "cmp.md"
    assert script.main(["labels", str(tmp_path), "grid_K121:voda_cell", "--episodes", "20",
                        "--out", str(out)]) == 0
    text = out.read_text()
    diff, low, high = iqm_difference_ci(np.array(b), np.array(a))
    assert "| thesis | voda_cell - grid_K121 | 1 | 4 |" in text
    assert f"{diff:+.1f} [{low:+.1f}, {high:+.1f}]" in text
    assert "dead_zone / voda_cell - grid_K121 / 1: seeds [0, 1, 2, 3] against [0]" in text


def test_paths_pair_per_sample_with_each_batched_n_and_need_equal_overrides(script, tmp_path):
    per, bat = tmp_path / "per", tmp_path / "bat"
    for seed in range(3):
        _record(per, "voda", seed, 100.0 + seed)
        _record(bat, "voda", seed, 90.0 + seed, n_envs=64)
        _record(bat, "voda", seed, 95.0 + seed, n_envs=16)
        _record(per, "grid_K121", seed, 50.0)
        _record(bat, "grid_K121", seed, 60.0, n_envs=64, overrides=TRAINING + ["agent.alpha=0.3"])
    out = tmp_path / "paths.md"
    assert script.main(["paths", str(per), str(bat), "--episodes", "20", "--out", str(out)]) == 0
    text = out.read_text()
    assert "| thesis | voda | 16 | 3 |" in text and "| thesis | voda | 64 | 3 |" in text
    assert "| -10.0 [" in text and "| -5.0 [" in text
    assert "thesis / grid_K121 / 64: different config overrides" in text


def test_reached_scores_each_seed_over_its_reached_starts(script, tmp_path):
    def per_start(returns):  # a return <= 0 stands for a lost start
        return [{"full_return": r, "success": r > 0, "decisions": 50 if r > 0 else 1000}
                for r in returns]

    starts = {"grid_K121": [[100.0, 102.0], [101.0, 103.0], [99.0, 100.0]],
              "voda_K121": [[110.0, -100.0], [104.0, 106.0], [105.0, -90.0]]}
    for label, seeds in starts.items():
        for seed, returns in enumerate(seeds):
            record = _record(tmp_path, label, seed, float(np.mean(returns)))
            record["per_start"] = per_start(returns)
            if label == "voda_K121" and seed == 0:
                record["per_start"][0]["decisions"] = 60
            (tmp_path / "runs" / f"{record['key']}.json").write_text(json.dumps(record))
    out = tmp_path / "reached.md"
    assert script.main(["labels", str(tmp_path), "grid_K121:voda_K121", "--episodes", "20",
                        "--reached", "--out", str(out)]) == 0
    text = out.read_text()
    grid = np.array([101.0, 102.0, 99.5])
    voda = np.array([110.0, 105.0, 105.0])
    diff, low, high = iqm_difference_ci(voda, grid)
    assert f"{diff:+.1f} [{low:+.1f}, {high:+.1f}] | 0 / 2 |" in text
    decisions = np.mean([60.0, 50.0, 50.0]) / 50.0
    assert f"| 0 / 2 | {decisions:.2f} |" in text
    assert "reached the goal from (`--reached`)" in text
    # a seed that reached nothing has no reached-start score
    lost = _record(tmp_path, "voda_K121", 3, -100.0)
    lost["per_start"] = per_start([-100.0, -95.0])
    (tmp_path / "runs" / f"{lost['key']}.json").write_text(json.dumps(lost))
    keep = _record(tmp_path, "grid_K121", 3, 100.0)
    keep["per_start"] = per_start([100.0, 100.0])
    (tmp_path / "runs" / f"{keep['key']}.json").write_text(json.dumps(keep))
    with pytest.raises(SystemExit, match="a seed that reached no start"):
        script.main(["labels", str(tmp_path), "grid_K121:voda_K121", "--episodes", "20",
                     "--reached"])


def test_nothing_to_compare_is_an_error(script, tmp_path):
    _record(tmp_path, "voda", 0, 1.0, episodes=500)
    with pytest.raises(SystemExit, match="nothing to compare"):
        script.main(["labels", str(tmp_path), "grid_K121:voda"])
    with pytest.raises(SystemExit, match="not a directory"):
        script.main(["paths", str(tmp_path / "missing"), str(tmp_path)])
    with pytest.raises(SystemExit):
        script.main(["labels", str(tmp_path), "voda"])  # not A:B
