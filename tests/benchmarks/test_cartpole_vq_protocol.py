"""The CartPole study's protocol: configurations are chosen on tuning seeds, the table
reports only seeds that chose nothing, and the CSV keeps both sets."""

import csv

import pytest

TINY = ["--episodes", "2", "--eval-every", "1", "--eval-episodes", "1", "--final-episodes", "1"]


@pytest.fixture(scope="module")
def mod(load_benchmark):
    return load_benchmark("cartpole_vq")


def test_seed_sets_are_disjoint_and_training_never_uses_evaluation_episodes(mod):
    tuning, reported = (set(mod.SEED_SETS[k]) for k in ("tuning", "reported"))
    assert len(reported) == 10 and not tuning & reported
    train = [10_000 * s + e for s in tuning | reported for e in (0, 9_999)]
    assert max(train) < mod.EVAL_SEED0  # episodes 0..9999 of any seed stay below the evaluation seeds


def test_tuning_candidates_are_refused_on_reported_seeds(mod, tmp_path):
    cand = next(c["name"] for c in mod.configs() if c["stage"] == "tuning")
    with pytest.raises(SystemExit):
        mod.main([*TINY, "--seed-set", "reported", "--configs", cand, "--out-dir", str(tmp_path)])
    assert not (tmp_path / "cartpole_vq.csv").exists()


def test_an_existing_csv_needs_resume(mod, tmp_path):
    argv = [*TINY, "--seed-set", "reported", "--seeds", "1", "--configs", "grid_K96", "--out-dir", str(tmp_path)]
    assert mod.main(argv) == 0
    with pytest.raises(SystemExit):
        mod.main(argv)
    assert mod.main([*argv, "--resume"]) == 0


def test_table_uses_reported_rows_only_and_csv_keeps_both(mod, tmp_path):
    out = str(tmp_path)
    assert mod.main([*TINY, "--seed-set", "tuning", "--seeds", "2", "--configs", "grid_K96", "--out-dir", out]) == 0
    assert mod.main([*TINY, "--seed-set", "reported", "--seeds", "2", "--configs", "grid_K96",
                     "--out-dir", out, "--resume"]) == 0
    rows = list(csv.DictReader((tmp_path / "cartpole_vq.csv").open()))
    assert sorted((r["seed_set"], r["seed"]) for r in rows) == [
        ("reported", "100"), ("reported", "101"), ("tuning", "1000"), ("tuning", "1001")]
    # make the tuning rows perfect: the reported table and the target line must not change
    for r in rows:
        r["final_mean_length"] = 500.0 if r["seed_set"] == "tuning" else 20.0
    cfgs = mod.configs()
    loaded = list({(r["config"], int(r["seed"])): dict(r, seed=int(r["seed"]), final_K=int(r["final_K"]),
                                                         wall_s=float(r["wall_s"]),
                                                         episodes_to_475=r["episodes_to_475"])
                   for r in rows}.values())
    rep = mod.summarise(loaded, cfgs, "reported")
    tun = mod.summarise(loaded, cfgs, "tuning")
    assert rep[0]["length_mean"] == 20.0 and rep[0]["seed_list"] == [100, 101] and rep[0]["seeds_ge_475"] == 0
    assert tun[0]["length_mean"] == 500.0 and tun[0]["seed_list"] == [1000, 1001]
    md = (tmp_path / "cartpole_vq.md").read_text()
    rep_part, tun_part = md.split("## Tuning seeds")
    assert "| grid_K96 | grid |" in rep_part and "| 100-101 |" in rep_part and "1000" not in rep_part.split("## Reported seeds")[1]
    assert "| 1000-1001 |" in tun_part


def test_rows_labelled_with_the_wrong_seed_set_are_refused(mod, tmp_path):
    argv = [*TINY, "--seed-set", "reported", "--seeds", "1", "--configs", "grid_K96", "--out-dir", str(tmp_path)]
    assert mod.main(argv) == 0
    path = tmp_path / "cartpole_vq.csv"
    path.write_text(path.read_text().replace(",reported,100,", ",tuning,100,"))
    with pytest.raises(SystemExit):
        mod.main([*argv, "--resume"])


def test_collapses_are_levels_that_end_below_the_previous_K(mod):
    # (episode:samples:T:K); level 2 (58 samples) loses 35, level 4 (12 samples) loses 1
    lv = mod.parse_levels("280:9000:0.0015:59 288:9058:0.0012:24 300:11058:0.001:40 301:11070:0.001:39")
    assert lv[1] == (288, 9058, 0.0012, 24)
    assert mod.collapses(lv) == [(288, 58, 0.0012, 59, 24)]
    assert mod.collapses(lv, min_drop=1) == [(288, 58, 0.0012, 59, 24), (301, 12, 0.001, 40, 39)]


def test_cartpole_study_tiny_budget(mod, tmp_path):
    """Smoke test: the study runs end to end at a tiny budget and writes its files."""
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
