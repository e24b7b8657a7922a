"""Sweeps: results per run keyed by the spec, resumable, the same on every backend."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from camp_mujoco.experiments.evaluation import TRAJECTORIES, load_trajectories
from camp_mujoco.experiments.sweep import RunSpec, SweepError, load_results, run_sweep
from camp_mujoco.scenario import load_scenario

TINY = ("training.episodes=2", "training.eval_every=2", "training.eval_starts=2",
        "training.checkpoint_every=2")


def _specs():
    return [RunSpec("grid", "open_hall", seed=s, overrides=TINY, label="grid") for s in (0, 1)]


def test_keys_are_stable_and_distinct():
    a, b = _specs()
    assert a.key != b.key and len(a.key) == 16
    assert RunSpec("grid", "open_hall", 0, TINY, "grid").key == a.key


def test_resume_computes_only_missing_runs(tmp_path):
    specs = _specs()
    first = run_sweep(specs[:1], tmp_path, backend="serial", progress=False)
    assert first["computed"] == [specs[0].key]
    stored = (tmp_path / "runs" / f"{specs[0].key}.json").read_text()
    second = run_sweep(specs, tmp_path, backend="serial", progress=False)
    assert second["skipped"] == [specs[0].key] and second["computed"] == [specs[1].key]
    assert (tmp_path / "runs" / f"{specs[0].key}.json").read_text() == stored
    assert [r["key"] for r in second["results"]] == [s.key for s in specs]
    assert all("success_rate" in r["summary"] for r in second["results"])


def test_process_pool_equals_serial(tmp_path):
    specs = _specs()
    serial = run_sweep(specs, tmp_path / "s", backend="serial", progress=False)["results"]
    pooled = run_sweep(specs, tmp_path / "p", backend="process", workers=2,
                       progress=False)["results"]
    for a, b in zip(serial, pooled):
        assert a["per_start"] == b["per_start"]
        assert a["summary"] == b["summary"]


def test_planner_runs(tmp_path):
    spec = RunSpec("astar", "open_hall", seed=0, label="astar")
    (record,) = run_sweep([spec], tmp_path, backend="serial", progress=False)["results"]
    assert record["summary"]["success_rate"] == 1.0
    assert len(record["per_start"]) == 10
    starts, tracks = load_trajectories(tmp_path / "work" / spec.key / TRAJECTORIES)
    assert starts == [tuple(p["start"]) for p in record["per_start"]]
    goal = load_scenario("open_hall").layout.goal
    for track, start in zip(tracks, starts):  # from the start to within the goal circle
        np.testing.assert_allclose(track[0], start[:2], atol=1e-4)
        assert np.hypot(*(track[-1] - goal.xy)) <= goal.tolerance + 1e-3


def test_learner_records_and_trajectories(tmp_path):
    (spec,) = _specs()[:1]
    (record,) = run_sweep([spec], tmp_path, backend="serial", progress=False)["results"]
    assert record["episodes"] == 2 and record["K"] == 121
    starts, tracks = load_trajectories(tmp_path / "work" / spec.key / TRAJECTORIES)
    assert starts == [tuple(p["start"]) for p in record["per_start"]] and len(tracks) == 2


@pytest.mark.parametrize("spec, match", [
    (RunSpec("sac", "open_hall"), "unknown method 'sac'"),  # dqn is a method now
    (RunSpec("dqn", "open_hall", overrides=("deep_rl.steps=1",)), "deep_rl.steps"),
    (RunSpec("grid", "atlantis"), "atlantis"),
    (RunSpec("grid", "open_hall", overrides=("agent.alpah=0.5",)), "agent.alpah"),
    (RunSpec("grid", "open_hall", seed=-1), "seed -1"),
    (RunSpec("astar", "open_hall", overrides=("agent.alpha=0.5",)), "planner 'astar'"),
    (RunSpec("oracle", "open_hall", overrides=("training.eval_starts=0",)), "eval_starts=0"),
    (RunSpec("missing/config.toml", "open_hall"), "no such config file"),
])
def test_invalid_specs_fail_before_anything_is_written(tmp_path, spec, match):
    good = _specs()[0]
    with pytest.raises(ValueError, match=match):
        run_sweep([good, spec], tmp_path / "out", backend="serial", progress=False)
    assert not (tmp_path / "out").exists()


def test_unreadable_result_record_is_named(tmp_path):
    spec = _specs()[0]
    path = tmp_path / "runs" / f"{spec.key}.json"
    path.parent.mkdir(parents=True)
    path.write_text("[1, 2")
    with pytest.raises(SweepError, match="unreadable result record"):
        load_results(tmp_path, [spec])
    path.write_text('{"key": "someone-else", "summary": {}}')
    with pytest.raises(SweepError, match="not a result record"):
        load_results(tmp_path, [spec])


def test_killed_sweep_resumes_without_repeating(tmp_path):
    specs = [RunSpec("grid", "open_hall", seed=s, overrides=TINY, label="grid") for s in range(4)]
    script = (
        "import sys\n"
        "from camp_mujoco.experiments.sweep import RunSpec, run_sweep\n"
        f"specs = [RunSpec('grid', 'open_hall', seed=s, overrides={TINY!r}, label='grid') "
        "for s in range(4)]\n"
        f"run_sweep(specs, {str(tmp_path)!r}, backend='serial', progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.time() + 120

    def finished():  # pathlib's "*" also matches the writer's hidden temporary files
        return [p for p in (tmp_path / "runs").glob("*.json") if not p.name.startswith(".")]

    while time.time() < deadline and not finished():
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    done_before = {p.name: p.read_text() for p in finished()}
    assert 1 <= len(done_before) < 4, "the sweep should have been killed mid-way"
    result = run_sweep(specs, tmp_path, backend="serial", progress=False)
    assert set(result["skipped"]) == {n[:-5] for n in done_before}
    assert len(result["computed"]) == 4 - len(done_before)
    for name, text in done_before.items():
        assert (tmp_path / "runs" / name).read_text() == text
    assert len(load_results(tmp_path, specs)) == 4
    assert not list((tmp_path / "runs").glob(".*"))  # no temporary files left behind


def test_bad_sweeps_raise(tmp_path):
    with pytest.raises(SweepError, match="backend"):
        run_sweep(_specs(), tmp_path, backend="slurm")
    with pytest.raises(SweepError, match="twice"):
        run_sweep(_specs()[:1] * 2, tmp_path, backend="serial")


def test_key_follows_the_config_content_not_its_comments(tmp_path):
    mine = tmp_path / "mine.toml"
    mine.write_text("[training]\nepisodes = 2\n")
    key = RunSpec(str(mine), "open_hall").key
    mine.write_text("# a comment\n[training]\nepisodes = 2   # same value\n")
    assert RunSpec(str(mine), "open_hall").key == key
    mine.write_text("[training]\nepisodes = 3\n")
    assert RunSpec(str(mine), "open_hall").key != key
    assert RunSpec("astar", "open_hall").key == RunSpec("astar", "open_hall").key


def _copy_scenario(src_name, dst):
    from camp_mujoco.resources import data_dir

    dst.write_text((data_dir() / f"{src_name}.toml").read_text())
    return dst


def test_key_follows_the_scenario_content_not_its_path(tmp_path):
    a = _copy_scenario("open_hall", tmp_path / "a.toml")
    key = RunSpec("astar", str(a)).key
    assert key == RunSpec("astar", "open_hall").key  # same content as the shipped file
    b = tmp_path / "sub" / "b.toml"
    b.parent.mkdir()
    b.write_text("# moved and commented\n" + a.read_text())
    assert RunSpec("astar", str(b)).key == key
    a.write_text(a.read_text().replace("tolerance = 1.0", "tolerance = 1.5"))
    assert RunSpec("astar", str(a)).key != key
    assert RunSpec("grid", str(a)).key != RunSpec("grid", str(b)).key


def test_edited_scenario_is_computed_again(tmp_path):
    """Issue #15 item 1: an edited scenario gave '0 runs computed, 2 reused'."""
    scenario = _copy_scenario("open_hall", tmp_path / "hall.toml")
    spec = RunSpec("astar", str(scenario), label="astar")
    out = tmp_path / "out"
    first = run_sweep([spec], out, backend="serial", progress=False)
    assert first["computed"] == [spec.key]
    assert run_sweep([spec], out, backend="serial", progress=False)["skipped"] == [spec.key]
    scenario.write_text(scenario.read_text().replace("position = [32.0, 30.0]",
                                                     "position = [30.0, 30.0]"))
    edited = RunSpec("astar", str(scenario), label="astar")
    again = run_sweep([edited], out, backend="serial", progress=False)
    assert again["computed"] == [edited.key] and again["skipped"] == []
    (record,) = again["results"]
    final = [p["start"] for p in record["per_start"]]
    assert final and record["key"] != first["results"][0]["key"]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_pool_workers_exit_when_the_parent_is_killed(tmp_path):
    """Issue #15 item 6: after kill -9 of the benchmark, its workers finished the queue and
    stayed alive."""
    import os
    import signal

    script = (
        "import time\n"
        "from camp_mujoco.experiments.sweep import process_pool\n"
        "pool = process_pool(2)\n"
        "futures = [pool.submit(time.sleep, 60) for _ in range(6)]\n"
        "time.sleep(1.0)\n"
        "print(*[p.pid for p in pool._processes.values()], flush=True)\n"
        "time.sleep(120)\n")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        workers = [int(p) for p in parent.stdout.readline().split()]
        assert len(workers) == 2 and all(_alive(p) for p in workers)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(10)
        deadline = time.monotonic() + 10.0
        while any(_alive(p) for p in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(p) for p in workers)
    finally:
        parent.kill()


# ------------------------------------------------------------------ batched runs (n_envs)
def test_per_sample_keys_are_those_of_the_stored_results():
    """n_envs = 1 leaves every key as it was: the committed benchmark results still resume."""
    from pathlib import Path

    runs = sorted((Path(__file__).resolve().parents[2] / "benchmarks" / "results"
                   / "grid_vs_oda_2000ep" / "runs").glob("*.json"))
    assert len(runs) >= 10
    for path in runs[:: max(1, len(runs) // 10)]:
        record = json.loads(path.read_text())
        spec = RunSpec(record["method"], record["scenario"], record["seed"],
                       tuple(record["overrides"]), record["label"])
        assert spec.key == path.stem
        assert RunSpec(**{**spec.__dict__, "n_envs": 1}).key == path.stem
        if record["method"] not in ("astar", "oracle"):
            assert RunSpec(**{**spec.__dict__, "n_envs": 4}).key != path.stem


def test_batched_runs_train_batched_under_their_own_key(tmp_path):
    from camp_mujoco.experiments.batched_training import train_batched
    from camp_mujoco.experiments.sweep import learner_config

    per_sample = _specs()[0]
    batched = RunSpec(**{**per_sample.__dict__, "n_envs": 3})
    assert batched.key != per_sample.key
    result = run_sweep([per_sample, batched], tmp_path, backend="serial", progress=False)
    assert result["computed"] == [per_sample.key, batched.key]  # neither reuses the other
    rec_s, rec_b = result["results"]
    assert (rec_s["n_envs"], rec_b["n_envs"]) == (1, 3)
    direct = train_batched(learner_config(batched), tmp_path / "direct", 3, progress=False)
    assert direct["n_envs"] == 3
    assert rec_b["per_start"] == direct["per_start"] and rec_b["summary"] == direct["summary"]
    again = run_sweep([batched], tmp_path, backend="serial", progress=False)
    assert again["skipped"] == [batched.key] and again["computed"] == []


@pytest.mark.parametrize("spec, match", [
    (RunSpec("grid", "open_hall", overrides=TINY, n_envs=0), "n_envs 0"),
    (RunSpec("grid", "open_hall", overrides=TINY, n_envs=True), "n_envs True"),
    (RunSpec("astar", "open_hall", n_envs=2), "batched training is for the Q-learners"),
    (RunSpec("grid", "open_hall", overrides=TINY + ("env.kwargs.action_mask=true",
                                                    "agent.use_action_mask=true"), n_envs=2),
     "env.kwargs.action_mask"),
    (RunSpec("grid", "open_hall", overrides=TINY + ('env.id="camp_mujoco/CampNavMujoco-v0"',),
             n_envs=2), "env.id"),
    (RunSpec("grid", "open_hall", overrides=TINY + ("agent.hold_action=true",), n_envs=2),
     "agent.hold_action"),
])
def test_batched_specs_without_a_batched_path_fail_first(tmp_path, spec, match):
    with pytest.raises(ValueError, match=match):
        run_sweep([_specs()[0], spec], tmp_path / "out", backend="serial", progress=False)
    assert not (tmp_path / "out").exists()
