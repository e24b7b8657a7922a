"""The trade-off sweep: Pareto fronts and CIs by hand, weight validation, learner points from
benchmark records, tables, and the script end to end on one cheap point."""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from camp_mujoco.experiments import tradeoff
from camp_mujoco.experiments.tradeoff import (TradeoffPoint, learner_points, mean_ci,
                                              pareto_front, variant_of, weight_grid)


def test_pareto_front_by_hand():
    #          0    1    2    3    4    5
    cost = [10.0, 12.0, 11.0, 15.0, 10.0, 20.0]
    benefit = [1.0, 3.0, 0.5, 3.0, 1.0, float("nan")]
    # 2 is dominated by 0 (cheaper, better); 3 by 1 (same benefit, dearer); 4 repeats 0;
    # 5 is NaN
    assert pareto_front(cost, benefit).tolist() == [0, 1]
    assert pareto_front([1.0, 2.0, 3.0], [3.0, 2.0, 1.0]).tolist() == [0]
    assert pareto_front([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]).tolist() == [0, 1, 2]
    assert pareto_front([], []).tolist() == []
    with pytest.raises(ValueError):
        pareto_front([1.0], [1.0, 2.0])


def test_mean_ci_by_hand():
    point, low, high = mean_ci([1.0, 2.0, 3.0, 4.0, 5.0], seed=1)
    assert point == 3.0 and 1.0 <= low < 3.0 < high <= 5.0
    assert mean_ci([2.0, 2.0]) == (2.0, 2.0, 2.0)
    assert mean_ci([2.0, float("nan")]) == (2.0, 2.0, 2.0)
    assert all(math.isnan(v) for v in mean_ci([float("nan")]))


def test_weights_are_validated():
    points = weight_grid(["thesis"], [0, 1], [0, 10])
    assert [(p.beta, p.gamma) for p in points] == [(0, 0), (0, 10), (1, 0), (1, 10)]
    assert points[1].weights == (1.0, 0.0, 10.0) and points[1].key == "thesis_b0_g10"
    for bad in (-1.0, float("nan"), float("inf"), True, "3"):
        with pytest.raises(ValueError, match="beta"):
            TradeoffPoint("thesis", bad, 0.0)
    with pytest.raises(ValueError, match="gamma"):
        weight_grid(["thesis"], [0.0], [-0.5])
    with pytest.raises(ValueError, match="repeated"):
        weight_grid(["thesis"], [1.0, 1.0], [0.0])
    with pytest.raises(ValueError, match="at least"):
        weight_grid([], [1.0], [0.0])
    with pytest.raises(ValueError, match="workers"):
        tradeoff.run_tradeoff(points, "/nonexistent", workers=0)


def test_variant_of_reads_the_reward_weights():
    assert variant_of([]) == "full"
    assert variant_of(["training.episodes=5", "env.reward_weights=[1.0, 0.0, 0.0]"]) == "motion"
    assert variant_of(["env.reward_weights=[1, 1, 0]"]) == "motion+signal"
    assert variant_of(["env.reward_weights=[1, 2, 0]"]) == "[1.0, 2.0, 0.0]"


def _write_run(d: Path, name: str, label: str, seed: int, overrides, **summary):
    base = {key: 0.0 for key in tradeoff.LEARNER_KEYS}
    base.update(summary)
    record = {"key": name, "method": label, "label": label, "scenario": "thesis", "seed": seed,
              "overrides": overrides, "summary": base,
              "per_start": [{"success": True, "time_s": base["mean_time_s"],
                             "mean_throughput_mbps": 50.0, "handover_interruption_s": 0.04},
                            {"success": False, "time_s": 3000.0,
                             "mean_throughput_mbps": 5.0, "handover_interruption_s": 0.4}]}
    (d / "runs").mkdir(parents=True, exist_ok=True)
    (d / "runs" / f"{name}.json").write_text(json.dumps(record))


def test_learner_points_group_by_label_and_variant(tmp_path):
    motion = ["env.reward_weights=[1.0, 0.0, 0.0]"]
    for seed, t in enumerate((100.0, 110.0, 120.0)):
        _write_run(tmp_path / "a", f"m{seed}", "voda", seed, motion, mean_time_s=t)
        _write_run(tmp_path / "b", f"f{seed}", "voda", seed, [], mean_time_s=2 * t)
    _write_run(tmp_path / "b", "planner", "oracle", 0, [], mean_time_s=1.0)  # not a learner
    points = learner_points([tmp_path / "a", tmp_path / "b"])
    assert [(p["label"], p["variant"], p["seeds"]) for p in points] == [
        ("voda", "full", 3), ("voda", "motion", 3)]
    assert points[1]["mean_time_s"] == pytest.approx(110.0)
    low, high = points[1]["mean_time_s_ci"]
    assert 100.0 <= low <= 110.0 <= high <= 120.0
    assert points[1]["source"] == str(tmp_path / "a")
    assert points[1]["mean_success_time_s"] == pytest.approx(110.0)  # the failures ignored
    assert points[1]["seeds_with_success"] == 3
    assert points[1]["arrivals_throughput_mbps"] == pytest.approx(50.0)
    assert points[1]["arrivals_handover_interruption_s"] == pytest.approx(0.04)
    assert np.isnan(points[1]["arrivals_mean_rsrp_dbm"])  # not recorded by these runs
    tradeoff.write_tables([_record("thesis_astar", "astar", None, None, 90.0, -89.0)], tmp_path,
                          "cmd", "machine", points)
    row = next(line for line in (tmp_path / "results.md").read_text().splitlines()
               if line.startswith("| voda | motion |"))
    assert "| 50 [50, 50] |" in row and "| 40 [40, 40] |" in row and "| - |" in row
    assert learner_points([tmp_path / "a", tmp_path / "b"], labels=["grid_K121"]) == []


def _record(key, method, beta, gamma, time_s, rsrp, success=1.0):
    summary = {k: 1.0 for k in ("mean_relative_path_length", "mean_full_return",
                                "mean_throughput_mbps", "mean_p5_throughput_mbps",
                                "mean_time_below_poor_s", "mean_outage_s", "mean_handovers",
                                "mean_handover_interruption_s", "mean_signal_term",
                                "mean_handover_term")}
    summary.update(success_rate=success, mean_time_s=time_s, mean_rsrp_dbm=rsrp)
    return {"key": key, "method": method, "scenario": "thesis", "beta": beta, "gamma": gamma,
            "eval_seed": 12345, "solve_s": 1.0, "eval_s": 1.0, "plans_own": 10,
            "plans_astar": 0, "summary": summary}


def test_tables_mark_the_front_among_complete_planner_rows(tmp_path):
    records = [_record("a", "astar", None, None, 90.0, -89.0),
               _record("b", "oracle", 0.0, 0.0, 100.0, -88.0),
               _record("c", "oracle", 1.0, 0.0, 110.0, -88.5),  # dominated by b
               _record("d", "oracle", 100.0, 0.0, 20.0, -70.0, success=0.0)]  # crashes
    tradeoff.write_tables(records, tmp_path, "cmd", "machine")
    rows = {r["method"] + str(r["beta"]): r for r in tradeoff._rows(records)}
    assert rows["astarNone"]["on_front_rsrp"] is True and rows["oracle0.0"]["on_front_rsrp"]
    assert rows["oracle1.0"]["on_front_rsrp"] is False
    assert rows["oracle100.0"]["on_front_rsrp"] == ""  # not a candidate
    text = (tmp_path / "results.md").read_text()
    assert "Command: `cmd`" in text and "Machine: machine" in text and "## thesis" in text
    assert (tmp_path / "results.csv").read_text().count("\n") == 5


def test_script_runs_one_point_end_to_end(tmp_path):
    """One cheap point (long_hall, beta = 1, gamma = 0, 1 start) through the script: the
    record carries the link metrics, a rerun resumes from it, and ``--retrace`` rebuilds
    lost trajectories with the same summary."""
    root = Path(__file__).resolve().parents[2] / "benchmarks"
    sys.path.insert(0, str(root))
    try:
        import tradeoff as script
    finally:
        sys.path.remove(str(root))
    argv = ["--scenarios", "long_hall", "--betas", "1", "--gammas", "0", "--eval-starts", "1",
            "--no-figures", "--out", str(tmp_path)]
    assert script.main(argv) == 0
    record = json.loads((tmp_path / "runs" / "long_hall_b1_g0.json").read_text())
    assert record["weights"] == [1.0, 1.0, 0.0] and record["eval_seed"] == 12345
    summary = record["summary"]
    assert summary["success_rate"] == 1.0
    assert np.isfinite(summary["mean_p5_throughput_mbps"])
    assert summary["mean_handover_interruption_s"] == pytest.approx(0.04 * summary["mean_handovers"])
    assert summary["mean_signal_term"] < 0
    assert (tmp_path / "runs" / "long_hall_astar.json").is_file()
    assert (tmp_path / "work" / "long_hall_b1_g0" / "final_trajectories.npz").is_file()
    stamp = (tmp_path / "runs" / "long_hall_b1_g0.json").stat().st_mtime_ns
    assert script.main(argv) == 0  # resumes: nothing recomputed
    assert (tmp_path / "runs" / "long_hall_b1_g0.json").stat().st_mtime_ns == stamp
    assert "long_hall_b1_g0" in (tmp_path / "results.md").read_text() or \
        "| oracle | 1 | 0 |" in (tmp_path / "results.md").read_text()
    # --retrace rebuilds lost trajectories by re-running the point, checked against its record
    import shutil

    shutil.rmtree(tmp_path / "work" / "long_hall_astar")
    stored = json.loads((tmp_path / "runs" / "long_hall_astar.json").read_text())["summary"]
    assert script.main(argv[:-3] + ["--figures", "trajectories", "--retrace",
                                    "--out", str(tmp_path)]) == 0
    assert (tmp_path / "work" / "long_hall_astar" / "final_trajectories.npz").is_file()
    again = json.loads((tmp_path / "runs" / "long_hall_astar.json").read_text())["summary"]
    assert again == stored
    assert (tmp_path / "trajectories_long_hall.png").is_file()
    assert not (tmp_path / "pareto_long_hall.png").exists()  # not among --figures
    with pytest.raises(SystemExit):
        script.main(argv[:-3] + ["--figures", "no_such_figure", "--out", str(tmp_path)])
    with pytest.raises(SystemExit):
        script.main(["--betas", "-1", "--out", str(tmp_path)])
    with pytest.raises(SystemExit):
        script.main(["--scenarios", "no_such_scenario", "--out", str(tmp_path)])


def test_monotonicity_finds_violations_by_hand():
    records = [_record(f"k{b}{g}", "oracle", b, g, 100.0, -90.0) for b in (0.0, 1.0, 3.0)
               for g in (0.0, 1.0)]
    terms = {(0.0, 0.0): -3.0, (1.0, 0.0): -2.0, (3.0, 0.0): -2.5,  # falls from 1 to 3
             (0.0, 1.0): -3.0, (1.0, 1.0): -3.0, (3.0, 1.0): -1.0}
    handovers = {(0.0, 0.0): 1.0, (0.0, 1.0): 2.0,  # rises with gamma at beta 0
                 (1.0, 0.0): 1.0, (1.0, 1.0): 0.0, (3.0, 0.0): 1.0, (3.0, 1.0): 1.0}
    for r in records:
        r["summary"]["mean_signal_term"] = terms[(r["beta"], r["gamma"])]
        r["summary"]["mean_handovers"] = handovers[(r["beta"], r["gamma"])]
    (row,) = tradeoff.monotonicity(records + [_record("a", "astar", None, None, 1.0, -1.0)])
    assert row["signal_pairs"] == 4 and row["signal_violations"] == [(0.0, 1.0, 3.0, -2.0, -2.5)]
    assert row["handover_pairs"] == 3 and row["handover_violations"] == [(0.0, 0.0, 1.0, 1.0, 2.0)]


def test_pareto_figure_draws_oracle_astar_and_learners(tmp_path):
    from camp_mujoco.experiments.figures import pyplot
    from camp_mujoco.experiments.tradeoff_figures import pareto_figure

    records = [_record("a", "astar", None, None, 90.0, -89.0),
               _record("b", "oracle", 0.0, 0.0, 100.0, -88.0),
               _record("c", "oracle", 10.0, 1.0, 110.0, -87.0),
               _record("d", "oracle", 100.0, 10.0, 20.0, -70.0, success=0.0)]
    d = tmp_path / "bench"
    for seed in range(3):
        _write_run(d, f"v{seed}", "voda", seed, [], mean_time_s=120.0 + seed)
    learners = learner_points([d])
    path = pareto_figure(records, "thesis", tmp_path / "pareto_thesis.png", pyplot(),
                         learners)
    assert path.is_file() and path.stat().st_size > 10_000


def test_learner_trajectory_figure_from_the_seed_0_runs_that_left_trajectories(tmp_path):
    from camp_mujoco.experiments.evaluation import TRAJECTORIES, save_trajectories
    from camp_mujoco.experiments.figures import pyplot
    from camp_mujoco.experiments.tradeoff_figures import learner_trajectory_figure

    motion = ["env.reward_weights=[1.0, 0.0, 0.0]"]
    line = np.array([[2.0, 2.0], [10.0, 8.0], [20.0, 20.0]])
    for d, variant in ((tmp_path / "m", motion), (tmp_path / "f", [])):
        for seed in range(2):
            _write_run(d, f"v{seed}", "voda", seed, variant, mean_time_s=100.0 + seed)
        (d / "work" / "v0").mkdir(parents=True)
        save_trajectories(d / "work" / "v0" / TRAJECTORIES, [(2.0, 2.0, 0.0)] * 2,
                          [line, line + 1.0])
    _write_run(tmp_path / "f", "g0", "grid_K121", 0, [], mean_time_s=90.0)  # no work/
    points = learner_points([tmp_path / "m", tmp_path / "f"])
    routes = tradeoff.learner_tracks(points, "thesis", n_starts=1)
    assert sorted((r["label"], r["variant"]) for r in routes) == [("voda", "full"),
                                                                  ("voda", "motion")]
    assert all(len(r["tracks"]) == 1 for r in routes)
    np.testing.assert_allclose(routes[0]["tracks"][0], line, atol=1e-6)
    assert routes[0]["summary"]["mean_time_s"] == 100.0  # seed 0's own summary
    path = learner_trajectory_figure(routes, "thesis", tmp_path, pyplot())
    assert path == tmp_path / "learner_trajectories_thesis.png"
    assert path.stat().st_size > 10_000
    assert learner_trajectory_figure([], "thesis", tmp_path, pyplot()) is None


def test_trajectory_figure_keeps_an_earlier_figure_when_trajectories_are_missing(tmp_path):
    """A panel without stored trajectories: nothing is drawn, so a committed figure is not
    replaced by empty maps; with every panel's trajectories stored the figure is drawn."""
    from camp_mujoco.experiments.evaluation import TRAJECTORIES, save_trajectories
    from camp_mujoco.experiments.figures import pyplot
    from camp_mujoco.experiments.tradeoff_figures import (missing_trajectories,
                                                          trajectory_figure)

    records = [_record("thesis_astar", "astar", None, None, 90.0, -89.0),
               _record("thesis_b0_g0", "oracle", 0.0, 0.0, 100.0, -88.0),
               _record("thesis_b1_g1", "oracle", 1.0, 1.0, 100.0, -88.0)]  # not a panel
    earlier = tmp_path / "trajectories_thesis.png"
    earlier.write_bytes(b"committed figure")
    assert missing_trajectories(records, "thesis", tmp_path) == ["thesis_astar", "thesis_b0_g0"]
    line = np.array([[2.0, 2.0], [10.0, 8.0], [20.0, 20.0]])
    (tmp_path / "work" / "thesis_astar").mkdir(parents=True)
    save_trajectories(tmp_path / "work" / "thesis_astar" / TRAJECTORIES, [(2.0, 2.0, 0.0)],
                      [line])
    assert trajectory_figure(records, "thesis", tmp_path, pyplot()) is None
    assert earlier.read_bytes() == b"committed figure"
    (tmp_path / "work" / "thesis_b0_g0").mkdir()
    save_trajectories(tmp_path / "work" / "thesis_b0_g0" / TRAJECTORIES, [(2.0, 2.0, 0.0)],
                      [line + 1.0])
    assert missing_trajectories(records, "thesis", tmp_path) == []
    assert trajectory_figure(records, "thesis", tmp_path, pyplot()) == earlier
    assert earlier.stat().st_size > 10_000
