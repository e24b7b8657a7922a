"""benchmarks/tuning_runs.py: every candidate is a valid config, a run is a real camp train
run that is not repeated, the report pairs candidates with the bar, and reported seeds are
refused."""

import pytest

from camp_mujoco.experiments.config import load_config


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("tuning_runs")


def test_every_candidate_is_a_valid_config_of_its_own(script):
    for name, overrides in script.CANDIDATES.items():
        base = script.CANDIDATE_CONFIGS.get(name, "voda")
        config = load_config(base, list(overrides))
        assert config.quantizer.name == load_config(base).quantizer.name, name
    assert script.CANDIDATES["k121"] == ("quantizer.params.K_max=121",)
    assert set(script.CANDIDATE_CONFIGS) <= set(script.CANDIDATES)
    assert "--config" in (cmd := script.command("kd121", "thesis", 1000, 2, script.Path("/tmp/x")))
    assert cmd[cmd.index("--config") + 1] == "kdtree"


def test_a_run_reports_and_is_not_repeated(script, tmp_path, capsys):
    script.main(["run", "k121", "--out", str(tmp_path), "--scenarios", "open_hall",
                 "--seeds", "1000", "--episodes", "2", "--workers", "1"])
    final = tmp_path / "k121" / "open_hall_s1000" / "final_eval.json"
    assert final.exists(), (tmp_path / "k121" / "open_hall_s1000.log").read_text()
    stamp = final.stat().st_mtime_ns
    script.main(["run", "k121", "--out", str(tmp_path), "--scenarios", "open_hall",
                 "--seeds", "1000", "--episodes", "2", "--workers", "1"])
    assert final.stat().st_mtime_ns == stamp
    capsys.readouterr()
    script.main(["report", "k121", "--out", str(tmp_path), "--scenarios", "open_hall",
                 "--seeds", "1000"])
    assert "open_hall" in capsys.readouterr().out
    script.main(["report", "k121", "k121", "--out", str(tmp_path), "--scenarios", "open_hall",
                 "--seeds", "1000"])
    assert "paired mean difference" not in capsys.readouterr().out  # one pair: no CI
    script.main(["run", "k121", "--out", str(tmp_path), "--scenarios", "open_hall",
                 "--seeds", "1001", "--episodes", "2", "--workers", "1"])
    script.main(["report", "k121", "k121", "--out", str(tmp_path), "--scenarios", "open_hall",
                 "--seeds", "1000-1001"])
    assert ("k121 - k121: paired mean difference over 2 (scenario, seed) runs +0.0 [+0.0, +0.0]"
            in capsys.readouterr().out)
    script.main(["csv", "k121", "--out", str(tmp_path), "--scenarios", "open_hall",
                 "--seeds", "1000"])
    row = capsys.readouterr().out.strip().split(",")
    assert row[:3] == ["k121", "open_hall", "1000"] and len(row) == 9


def test_reported_seeds_are_refused(script, tmp_path):
    for seeds in ("0-3", "25", "8-12"):
        with pytest.raises(SystemExit):
            script.main(["run", "k121", "--out", str(tmp_path), "--seeds", seeds,
                         "--scenarios", "open_hall", "--episodes", "1"])
    assert not any(tmp_path.iterdir())  # refused before anything ran
    assert script.seed_range("1000-1002") == [1000, 1001, 1002]
