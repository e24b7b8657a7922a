"""camp benchmark: specs, aggregation by hand, tables, figures without matplotlib, wrapper."""

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from camp_mujoco.experiments import benchmark
from camp_mujoco.experiments.benchmark import (aggregate, build_specs, oda_vs_equal_k_grid,
                                                run_benchmark, write_figures, write_tables)
from camp_mujoco.experiments.sweep import PLANNER_EVAL, SweepError

ROOT = Path(__file__).resolve().parents[2]


def test_build_specs_covers_scenarios_methods_seeds():
    specs = build_specs(["thesis", "long_hall"], ["grid_K49", "oda", "astar"], seeds=2,
                        episodes=16, eval_starts=4, reward_variants=True,
                        overrides=["agent.alpha=0.3"])
    # per scenario: 2 grid + 2 oda + 1 astar + 2 x 2 reward variants
    assert len(specs) == 2 * (2 + 2 + 1 + 4)
    assert len({s.key for s in specs}) == len(specs)
    grid = [s for s in specs if s.label == "grid_K49" and s.scenario == "long_hall"]
    assert [s.seed for s in grid] == [0, 1] and grid[0].method == "grid"
    assert "quantizer.params.bins=[7, 7]" in grid[0].overrides
    assert "quantizer.params.high=[60.0, 15.0]" in grid[0].overrides
    assert grid[0].overrides[-1] == "agent.alpha=0.3"  # user overrides come last
    assert "training.episodes=16" in grid[0].overrides
    (astar,) = [s for s in specs if s.method == "astar" and s.scenario == "thesis"]
    assert astar.overrides == ("training.eval_starts=4",)  # planners: only the starts
    variants = {s.label for s in specs if s.label.startswith("oda_")}
    assert variants == {"oda_motion", "oda_motion_signal"}
    with pytest.raises(SweepError, match="unknown methods"):
        build_specs(["thesis"], ["oda", "sac"], 1, 1, 1, False)  # dqn is a method now
    with pytest.raises(SweepError, match="--seeds"):
        build_specs(["thesis"], ["oda"], 0, 1, 1, False)
    assert PLANNER_EVAL["eval_starts"] == 10  # the CLI default matches the planners'


def test_first_seed_moves_the_learners_seeds_not_the_planners():
    specs = build_specs(["thesis"], ["grid_K49", "voda_K121", "oracle"], seeds=3, episodes=16,
                        eval_starts=4, reward_variants=False, first_seed=20)
    assert [s.seed for s in specs if s.label == "grid_K49"] == [20, 21, 22]
    assert [s.seed for s in specs if s.label == "voda_K121"] == [20, 21, 22]
    assert [s.seed for s in specs if s.label == "oracle"] == [0]
    shifted = {s.key for s in specs}
    plain = {s.key for s in build_specs(["thesis"], ["grid_K49", "voda_K121", "oracle"], 3, 16,
                                        4, False)}
    assert shifted & plain == {s.key for s in specs if s.label == "oracle"}  # new runs
    for bad in (-1, 1.5, True):
        with pytest.raises(SweepError, match="--first-seed"):
            build_specs(["thesis"], ["oda"], 1, 1, 1, False, first_seed=bad)


def test_jittered_grid_is_the_grid_config_with_its_own_centres_per_seed():
    specs = build_specs(["long_hall"], ["grid_K121", "jitter_grid_K121"], seeds=2, episodes=8,
                        eval_starts=2, reward_variants=False)
    grid = [s for s in specs if s.label == "grid_K121"]
    jitter = [s for s in specs if s.label == "jitter_grid_K121"]
    assert {s.method for s in specs} == {"grid"}
    for g, j in zip(grid, jitter):
        assert set(j.overrides) - set(g.overrides) == {"quantizer.params.jitter=0.5",
                                                       f"quantizer.params.jitter_seed={j.seed}"}
    assert len({s.key for s in specs}) == 4


def test_jittered_grid_is_not_a_grid_the_learners_are_compared_with():
    records = [_record("voda", s, 10.0 * s, k=121) for s in range(4)]
    records += [_record("jitter_grid_K121", s, 50.0, k=121) for s in range(4)]
    records += [_record("grid_K400", s, 100.0, k=400) for s in range(4)]
    (row,) = oda_vs_equal_k_grid(records, aggregate(records))
    assert row["grid"] == "grid_K400"


def test_first_seed_reaches_the_command_line():
    from camp_mujoco.cli import build_parser
    from camp_mujoco.cli.benchmark import _command_line

    args = build_parser().parse_args(["benchmark", "--methods", "oda", "--seeds", "10",
                                      "--first-seed", "20"])
    assert args.first_seed == 20
    assert "--seeds 10 --first-seed 20 --episodes" in _command_line(args)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["benchmark", "--first-seed", "-1"])


def _record(label, seed, mean, success=1.0, k=None, scenario="thesis"):
    method = label if label in ("astar", "oracle") else "oda"
    r = {"key": f"{label}{seed}", "scenario": scenario, "label": label, "method": method,
         "seed": seed, "wall_s": 1.0,
         "summary": {"mean_full_return": mean, "success_rate": success, "mean_handovers": 1.0,
                     "mean_rsrp_dbm": -90.0, "iqm_full_return": mean, "collision_rate": 0.0,
                     "mean_decisions": 30.0, "mean_relative_path_length": 1.1,
                     "mean_time_below_poor_s": 0.0}}
    if k is not None:
        r["K"] = k
    return r


def test_aggregate_by_hand(tmp_path):
    records = [_record("oda", s, m, success=sr, k=k)
               for s, (m, sr, k) in enumerate([(10, 0.0, 100), (20, 1.0, 110), (30, 1.0, 120),
                                               (40, 1.0, 130)])]
    records.append(_record("oracle", 0, 50.0))
    rows = {r["method"]: r for r in aggregate(records)}
    oda = rows["oda"]
    assert oda["seeds"] == 4
    assert oda["iqm_full_return"] == pytest.approx(25.0)  # middle 50 % of 10, 20, 30, 40
    assert oda["ci_low"] <= 25.0 <= oda["ci_high"]
    assert oda["success_rate"] == pytest.approx(0.75)
    assert oda["K"] == pytest.approx(115.0)
    assert oda["fraction_of_oracle"] == pytest.approx(0.5)
    assert rows["oracle"]["fraction_of_oracle"] == pytest.approx(1.0)

    write_tables(records, list(rows.values()), tmp_path, "camp benchmark --test")
    with open(tmp_path / "results.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 5 and table[0]["mean_full_return"] == "10"
    md = (tmp_path / "results.md").read_text()
    assert "`camp benchmark --test`" in md
    assert "| thesis | oda | blind | 4 | 115 | 25.0 [" in md and "| 0.50 | 0.75 |" in md


def test_wrapper_script_is_camp_benchmark():
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "grid_vs_oda.py"), "--help"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    text = " ".join(run.stdout.split())
    assert "benchmarks/results/grid_vs_oda" in text and "--executor" in text


def test_oda_is_compared_with_the_grid_nearest_in_k(tmp_path):
    records = [_record("oda", s, m, k=130) for s, m in enumerate([10.0, 20.0, 30.0, 40.0])]
    records += [_record("grid_K121", s, m, success=0.5, k=121)
                for s, m in enumerate([0.0, 5.0, 10.0, 15.0])]
    records += [_record("grid_K400", s, 100.0, k=400) for s in range(4)]
    rows = aggregate(records)
    (row,) = oda_vs_equal_k_grid(records, rows)
    assert row["grid"] == "grid_K121" and row["grid_K"] == 121 and row["oda_K"] == 130
    assert row["difference"] == pytest.approx(25.0 - 7.5)  # IQM 25 vs IQM 7.5
    assert row["ci_low"] <= row["difference"] <= row["ci_high"]
    assert (row["oda_success"], row["grid_success"]) == (1.0, 0.5)
    write_tables(records, rows, tmp_path, "camp benchmark --test")
    md = (tmp_path / "results.md").read_text()
    assert "## Online VQ learners vs grids: the budget nearest in K, and the same K_max" in md
    assert "| thesis | oda | 130 | grid_K121 | 121 | nearest K | +17.5 [" in md
    assert oda_vs_equal_k_grid([r for r in records if r["label"] != "oda"], rows[:0]) == []


def test_masked_learners_are_their_learner_with_the_mask_on():
    specs = build_specs(["thesis"], ["grid_K121", "masked_grid_K121", "masked_voda"], seeds=1,
                        episodes=8, eval_starts=2, reward_variants=False)
    by_label = {s.label: s for s in specs}
    blind, masked = by_label["grid_K121"], by_label["masked_grid_K121"]
    assert masked.method == blind.method == "grid" and masked.key != blind.key
    assert set(masked.overrides) - set(blind.overrides) == {
        "env.kwargs.action_mask=true", "agent.use_action_mask=true"}
    assert by_label["masked_voda"].method == "voda"
    assert benchmark.track_of("masked_voda") == "masked"


def test_masked_learners_are_compared_with_the_masked_grid(tmp_path):
    records = [_record("masked_voda", s, m, k=130) for s, m in enumerate([10.0, 20.0, 30.0])]
    records += [_record("masked_grid_K121", s, 0.0, k=121) for s in range(3)]
    records += [_record("grid_K121", s, 100.0, k=121) for s in range(3)]
    (row,) = oda_vs_equal_k_grid(records, aggregate(records))
    assert (row["learner"], row["grid"]) == ("masked_voda", "masked_grid_K121")
    assert row["difference"] == pytest.approx(20.0)


def test_report_only_tabulates_stored_runs_and_computes_none(tmp_path):
    import json

    specs = build_specs(["thesis"], ["grid_K49"], seeds=2, episodes=8, eval_starts=2,
                        reward_variants=False)
    with pytest.raises(SweepError, match="none of the 2 runs is stored"):
        run_benchmark(["thesis"], ["grid_K49"], seeds=2, episodes=8, eval_starts=2,
                      out=tmp_path, figures=False, report_only=True)
    assert not (tmp_path / "results.md").exists()
    stored = {**_record("grid_K49", 0, 12.5, k=49), "key": specs[0].key, "method": "grid"}
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / f"{specs[0].key}.json").write_text(json.dumps(stored))
    result = run_benchmark(["thesis"], ["grid_K49"], seeds=2, episodes=8, eval_starts=2,
                           out=tmp_path, figures=False, report_only=True)
    assert result["computed"] == [] and result["missing"] == [specs[1].key]
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == [f"{specs[0].key}.json"]
    assert "| thesis | grid_K49 | blind | 1 | 49 | 12.5 [12.5, 12.5] |" in (tmp_path / "results.md").read_text()


def test_link_quality_table_from_the_summaries(tmp_path):
    link = {"mean_throughput_mbps": 300.0, "mean_p5_throughput_mbps": 120.0, "mean_outage_s": 1.5,
            "mean_handover_interruption_s": 0.04}
    records = [_record("oda", s, 10.0 * s) for s in range(2)]
    for i, r in enumerate(records):
        r["summary"].update({k: v * (i + 1) for k, v in link.items()})
    rows = aggregate(records)
    assert rows[0]["mean_throughput_mbps"] == pytest.approx(450.0)  # mean of 300 and 600
    write_tables(records, rows, tmp_path, "camp benchmark --test")
    md = (tmp_path / "results.md").read_text()
    assert "## Link quality along the evaluated paths" in md
    assert "| thesis | oda | 450 | 180 | 2.2 | 0.0 | 0.06 |" in md
    with open(tmp_path / "results.csv") as f:
        assert [row["mean_p5_throughput_mbps"] for row in csv.DictReader(f)] == ["120.0", "240.0"]
    # runs stored before the link metrics existed: no table, no made-up numbers
    old = [_record("oda", s, 10.0 * s) for s in range(2)]
    write_tables(old, aggregate(old), tmp_path, "camp benchmark --test")
    assert "Link quality" not in (tmp_path / "results.md").read_text()


def test_batched_benchmark_trains_batched_and_says_so(tmp_path, capsys):
    from camp_mujoco.cli import main

    specs = build_specs(["open_hall"], ["grid_K49", "voda", "astar"], seeds=2, episodes=8,
                        eval_starts=2, reward_variants=False, n_envs=4)
    assert {(s.label, s.n_envs) for s in specs} == {("grid_K49", 4), ("voda", 4), ("astar", 1)}
    per_sample = build_specs(["open_hall"], ["grid_K49"], 2, 8, 2, False)
    assert {s.key for s in per_sample}.isdisjoint(s.key for s in specs)
    with pytest.raises(SweepError, match="masked_voda.*without --batched"):
        build_specs(["open_hall"], ["voda", "masked_voda"], 1, 8, 2, False, n_envs=4)
    with pytest.raises(SweepError, match="--batched"):
        build_specs(["open_hall"], ["voda"], 1, 8, 2, False, n_envs=0)

    out = tmp_path / "bench"
    common = ["benchmark", "--scenarios", "open_hall", "--methods", "grid_K49", "--seeds", "1",
              "--episodes", "4", "--eval-starts", "2", "--executor", "serial", "--no-figures",
              "--no-progress", "--out", str(out)]
    assert main(common + ["--batched", "3"]) == 0
    text = (out / "results.md").read_text()
    assert "batched on N = 3 parallel episodes" in text and "--batched 3" in text
    (run,) = (out / "runs").iterdir()
    assert (out / "work" / run.stem / "final_eval.json").read_text().count('"n_envs": 3') == 1
    assert main(common) == 0  # the per-sample run is another run, not the stored one
    assert len(list((out / "runs").iterdir())) == 2
    assert "Learners trained per sample (`camp train`)." in (out / "results.md").read_text()
    assert main(common + ["--batched", "2", "--methods", "masked_grid_K121"]) == 2
    assert "without --batched" in capsys.readouterr().err


@pytest.mark.parametrize("k, bins", [(49, 7), (81, 9), (100, 10), (121, 11)])
def test_each_matched_budget_is_voda_at_the_grids_k(k, bins):
    specs = build_specs(["thesis"], [f"grid_K{k}", f"voda_K{k}", f"oda_K{k}"], seeds=1,
                        episodes=8, eval_starts=2, reward_variants=False)
    by_label = {s.label: s for s in specs}
    assert f"quantizer.params.bins=[{bins}, {bins}]" in by_label[f"grid_K{k}"].overrides
    assert bins * bins == k
    for learner in ("voda", "oda"):
        spec = by_label[f"{learner}_K{k}"]
        assert spec.method == learner
        assert f"quantizer.params.K_max={k}" in spec.overrides


def test_a_matched_budget_is_compared_with_its_own_grid_not_the_nearest():
    # voda_K100 ends nearer the 11 x 11 grid's K; its row is against the 10 x 10 grid
    records = [_record("voda_K100", s, m, k=118) for s, m in enumerate([50.0, 60.0, 70.0, 80.0])]
    records += [_record("grid_K100", s, m, k=100) for s, m in enumerate([0.0, 10.0, 20.0, 30.0])]
    records += [_record("grid_K121", s, 200.0, k=121) for s in range(4)]
    rows = aggregate(records)
    (row,) = oda_vs_equal_k_grid(records, rows)
    assert (row["learner"], row["grid"], row["basis"]) == ("voda_K100", "grid_K100", "same K_max")
    assert row["difference"] == pytest.approx(65.0 - 15.0)
