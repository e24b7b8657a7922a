"""Bad input to camp benchmark / train / eval / run: one clear line, status 2, no result file.

Each case names the offending thing (method, scenario, config key, checkpoint file) and
leaves no partial output: no ``runs/*.json``, no ``results.md`` / ``results.csv``, no
report, no eval JSON.
"""

import numpy as np
import pytest

from camp_mujoco.cli import main
from camp_mujoco.experiments.benchmark import build_specs

TINY_BENCH = ["--scenarios", "open_hall", "--methods", "grid_K49", "--seeds", "1",
              "--episodes", "2", "--eval-starts", "2", "--no-figures", "--no-progress"]


def _one_line_error(capsys, *names):
    err = capsys.readouterr().err
    assert err.startswith("camp: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for name in names:
        assert str(name) in err, (name, err)
    return err


def _no_results(out):
    if not out.exists():
        return
    assert not list(out.glob("runs/*.json"))
    for name in ("results.md", "results.csv", "report.md", "report.json"):
        assert not (out / name).exists()
    assert not [p for p in out.rglob(".*") if p.is_file()]  # no temporary files


@pytest.mark.parametrize("args, names", [
    (["--methods", "sac"], ["unknown methods", "sac"]),  # dqn is a method now
    (["--scenarios", "atlantis"], ["atlantis", "no such shipped scenario"]),
    (["--set", "agent.alpah=0.5"], ["agent.alpah", "unknown agent argument"]),
    (["--set", "training.episodes=-1"], ["training.episodes", "-1"]),
    (["--executor", "serial", "--set", "quantizer.params.bins=[0,0]"], ["quantizer.params"]),
])
def test_benchmark_bad_input_writes_nothing(tmp_path, capsys, args, names):
    out = tmp_path / "bench"
    assert main(["benchmark", *TINY_BENCH, "--out", str(out), *args]) == 2
    _one_line_error(capsys, *names)
    assert not out.exists()  # rejected before the output directory is made


def test_benchmark_config_file_with_unknown_key(tmp_path, capsys):
    from camp_mujoco.experiments.sweep import RunSpec, run_sweep

    bad = tmp_path / "mine.toml"
    bad.write_text("[training]\nepisodes = 2\nepisodez = 3\n")
    out = tmp_path / "sweep"
    with pytest.raises(ValueError) as err:
        run_sweep([RunSpec(str(bad), "open_hall", 0)], out, backend="serial", progress=False)
    assert str(bad) in str(err.value) and "training.episodez" in str(err.value)
    assert not out.exists()


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_benchmark_corrupt_checkpoint_names_it_and_stores_no_result(tmp_path, capsys, backend):
    out = tmp_path / "bench"
    (spec,) = build_specs(["open_hall"], ["grid_K49"], 1, 2, 2, False)
    ckpt = out / "work" / spec.key / "checkpoint.npz"
    ckpt.parent.mkdir(parents=True)
    ckpt.write_bytes(b"PK\x03\x04 not really a zip")
    assert main(["benchmark", *TINY_BENCH, "--executor", backend, "--out", str(out)]) == 2
    _one_line_error(capsys, ckpt)
    _no_results(out)
    assert ckpt.read_bytes() == b"PK\x03\x04 not really a zip"  # left as it was


def test_benchmark_corrupt_result_file_names_it(tmp_path, capsys):
    out = tmp_path / "bench"
    (spec,) = build_specs(["open_hall"], ["astar"], 1, 2, 2, False)
    stored = out / "runs" / f"{spec.key}.json"
    stored.parent.mkdir(parents=True)
    stored.write_text('{"key": "')
    args = [a if a != "grid_K49" else "astar" for a in TINY_BENCH]
    assert main(["benchmark", *args, "--executor", "serial", "--out", str(out)]) == 2
    _one_line_error(capsys, stored, "delete it")
    assert not (out / "results.md").exists() and not (out / "results.csv").exists()


def test_train_bad_input(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--config", "dqn", "--out", str(out)]) == 2
    _one_line_error(capsys, "dqn", "no shipped config")
    assert main(["train", "--config", "grid", "--set", "env.scenario=atlantis",
                 "--out", str(out)]) == 2
    _one_line_error(capsys, "env.scenario", "atlantis")
    bad = tmp_path / "bad.toml"
    bad.write_text("[quantizer]\nname = 'grid'\n[quantizer.params]\nbinz = [4, 4]\n")
    assert main(["train", "--config", str(bad), "--out", str(out)]) == 2
    _one_line_error(capsys, bad, "quantizer.params.binz")
    assert not out.exists()


def test_train_on_a_corrupt_checkpoint_leaves_the_directory_alone(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    ckpt = out / "checkpoint.npz"
    ckpt.write_bytes(b"garbage")
    assert main(["train", "--config", "grid", "--set", "training.episodes=2",
                 "--out", str(out)]) == 2
    _one_line_error(capsys, ckpt)
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.npz"]  # no config.json either


def test_eval_bad_input_writes_no_report(tmp_path, capsys):
    report = tmp_path / "eval.json"
    bad = tmp_path / "agent.npz"
    np.savez(bad, something=np.zeros(3))  # a valid .npz, but not an agent
    assert main(["eval", "--checkpoint", str(bad), "--out", str(report)]) == 2
    _one_line_error(capsys, bad)
    truncated = tmp_path / "cut.npz"
    truncated.write_bytes(bad.read_bytes()[:40])
    assert main(["eval", "--checkpoint", str(truncated), "--out", str(report)]) == 2
    _one_line_error(capsys, truncated)
    assert not report.exists()


def test_run_bad_input_writes_nothing(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["run", "--quick", "--scenario", "atlantis", "--out", str(out)]) == 2
    _one_line_error(capsys, "atlantis")
    assert not out.exists()
    bad = tmp_path / "hall.toml"
    bad.write_text("name = 'x'\n[hall]\nsize = [10, 10]\nshape = 'round'\n")
    assert main(["run", "--quick", "--scenario", str(bad), "--out", str(out)]) == 2
    _one_line_error(capsys, bad)
    assert not out.exists()
    afile = tmp_path / "a_file"
    afile.write_text("")
    assert main(["run", "--quick", "--out", str(afile)]) == 2
    _one_line_error(capsys, afile, "not a directory")
    with pytest.raises(SystemExit) as exc:  # argparse: usage error, status 2
        main(["run", "--episodes", "0"])
    assert exc.value.code == 2


# ---------------------------------------------------------------- issue #15 items 8, 9, 13
def _unwritable_dir(tmp_path):
    """A directory nobody may create files in (as root: sysfs, which is read-only)."""
    import os
    import stat

    if os.geteuid() != 0:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(stat.S_IRUSR | stat.S_IXUSR)
        return locked
    from pathlib import Path

    sysfs = Path("/sys/kernel")
    try:
        (sysfs / ".camp-probe").touch()
    except OSError:
        return sysfs
    pytest.skip("no read-only directory to test with")


def test_unwritable_outputs_fail_before_any_work(tmp_path, capsys):
    locked = _unwritable_dir(tmp_path)
    assert main(["train", "--config", "grid", "--out", str(locked / "run")]) == 2
    _one_line_error(capsys, locked / "run", "not writable")
    assert main(["benchmark", *TINY_BENCH, "--out", str(locked / "bench")]) == 2
    _one_line_error(capsys, locked / "bench", "not writable")
    assert main(["scenario", "render", "thesis", "-o", str(locked / "x.png")]) == 2
    _one_line_error(capsys, locked / "x.png", "not writable")
    assert main(["eval", "--checkpoint", "no-such.npz", "--out", str(locked / "e.json")]) == 2
    err = _one_line_error(capsys, locked / "e.json", "not writable")
    assert ".e.json." not in err  # no temporary file name


def test_train_out_naming_an_existing_file(tmp_path, capsys):
    existing = tmp_path / "notes.txt"
    existing.write_text("mine")
    assert main(["train", "--config", "grid", "--out", str(existing)]) == 2
    _one_line_error(capsys, existing, "existing file")
    assert existing.read_text() == "mine"


def test_default_train_out_stays_under_runs(tmp_path, monkeypatch):
    """Issue #15 item 8: --set env.scenario=../x.toml put the default --out outside runs/."""
    from camp_mujoco.experiments.config import load_config
    from camp_mujoco.resources import data_dir

    (tmp_path / "up").mkdir()
    (tmp_path / "hall.toml").write_text((data_dir() / "open_hall.toml").read_text())
    monkeypatch.chdir(tmp_path / "up")
    config = load_config("grid", ['env.scenario="../hall.toml"'])
    name = config.run_name()
    assert name == "CampNav-v0__hall__grid__seed0"
    assert "/" not in name and ".." not in name


def test_render_refuses_other_extensions(tmp_path, capsys):
    for name in ("pic.jpg", "pic.txt"):
        assert main(["scenario", "render", "thesis", "-o", str(tmp_path / name)]) == 2
        _one_line_error(capsys, name, "unknown extension")
        assert not (tmp_path / name).exists()


@pytest.mark.parametrize("command", [["eval", "--checkpoint", "x.npz"],
                                     ["video", "--planner", "astar"],
                                     ["record", "--planner", "astar"]])
def test_negative_seed_is_a_usage_error(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([*command, "--seed", "-1"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--seed: -1 must be >= 0" in err and "Traceback" not in err


@pytest.mark.parametrize("size", ["2562x480", "100000x100000"])
def test_video_size_beyond_the_offscreen_buffer(tmp_path, size, capsys):
    out = tmp_path / "v.webm"
    assert main(["video", "--planner", "astar", "--size", size, "-o", str(out)]) == 2
    _one_line_error(capsys, size, "2560")
    assert not out.exists()


@pytest.mark.parametrize("change", [
    lambda r: r.pop("summary") and r,
    lambda r: r["summary"].pop("mean_full_return") and r,
    lambda r: {**r, "seed": "zero"},
    lambda r: {**r, "summary": {**r["summary"], "success_rate": "all"}},
    lambda r: {**r, "label": None},
])
def test_benchmark_tampered_result_record_names_it(tmp_path, capsys, change):
    """Issue #15 item 9: a tampered record raised KeyError in the tables."""
    import json

    out = tmp_path / "bench"
    args = [a if a != "grid_K49" else "astar" for a in TINY_BENCH]
    assert main(["benchmark", *args, "--executor", "serial", "--out", str(out)]) == 0
    capsys.readouterr()
    (stored,) = (out / "runs").glob("*.json")
    stored.write_text(json.dumps(change(json.loads(stored.read_text()))))
    assert main(["benchmark", *args, "--executor", "serial", "--out", str(out)]) == 2
    _one_line_error(capsys, stored, "delete it")


def test_benchmark_on_a_scenario_path_names_files_by_its_stem(tmp_path, capsys):
    """Issue #15 item 14: figures went to curves_/path/to/x.toml.png, tables printed paths."""
    from camp_mujoco.resources import data_dir

    hall = tmp_path / "deep" / "my_hall.toml"
    hall.parent.mkdir()
    hall.write_text((data_dir() / "open_hall.toml").read_text())
    out = tmp_path / "bench"
    args = ["--scenarios", str(hall), "--methods", "astar", "--seeds", "1", "--no-progress",
            "--executor", "serial", "--out", str(out)]
    assert main(["benchmark", *args, "--no-figures"]) == 0
    table = (out / "results.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert "| my_hall | astar |" in table and not any(str(hall) in r for r in rows)
    assert main(["benchmark", *args]) == 0
    assert (out / "curves_my_hall.png").is_file()
    assert (out / "trajectories_my_hall.png").is_file()


def test_atomic_write_into_an_unwritable_directory_names_the_target(tmp_path):
    """Issue #15 item 13: the error named the temporary file."""
    from camp_mujoco.files.atomic import OutputPathError, atomic_write_text

    target = _unwritable_dir(tmp_path) / "report.json"
    with pytest.raises(OutputPathError) as info:
        atomic_write_text(target, "{}")
    assert str(target) in str(info.value) and ".report.json." not in str(info.value)
