"""Training loop: resuming equals never stopping; corrupt checkpoints fail clearly."""

import csv
import json

import numpy as np
import pytest

from camp_mujoco.agents import CheckpointError, HybridQAgent
from camp_mujoco.experiments.config import load_config
from camp_mujoco.experiments.training import (CHECKPOINT, FINAL_AGENT, episode_seed,
                                              load_checkpoint, train)

TINY = ["training.episodes=6", "training.eval_every=2", "training.eval_starts=2",
        "training.checkpoint_every=2", "quantizer.params.K_max=8",
        "quantizer.params.max_level_steps=20", "quantizer.params.T_min=20.0"]
WALL = ("train_wall_s", "wall_s", "decisions_per_s")


def _curve(path):
    with open(path) as f:
        return [{k: v for k, v in row.items() if k not in WALL} for row in csv.DictReader(f)]


def test_episode_seed_is_deterministic_and_distinct():
    assert episode_seed(0, 5) == episode_seed(0, 5)
    assert len({episode_seed(s, e) for s in range(3) for e in range(50)}) == 150


def test_resume_equals_uninterrupted(tmp_path):
    config = load_config("oda", TINY)
    full = train(config, tmp_path / "full", progress=False)
    part = tmp_path / "part"
    assert train(config, part, progress=False, stop_after=3) == {}
    agent, state = load_checkpoint(part / CHECKPOINT)
    assert state["episode"] == 3 and agent.episodes == 3
    assert not (part / "final_eval.json").exists()
    resumed = train(config, part, progress=False)

    a = HybridQAgent.load(tmp_path / "full" / FINAL_AGENT)
    b = HybridQAgent.load(part / FINAL_AGENT)
    assert a.quantizer.K == b.quantizer.K
    np.testing.assert_array_equal(a.q_table, b.q_table)
    np.testing.assert_array_equal(a.visit_counts, b.visit_counts)
    np.testing.assert_array_equal(a.quantizer.mu, b.quantizer.mu)
    assert a.rng.bit_generator.state == b.rng.bit_generator.state
    assert _curve(tmp_path / "full" / "curve.csv") == _curve(part / "curve.csv")
    assert len(_curve(part / "curve.csv")) == 3
    assert full["per_start"] == resumed["per_start"]
    saved = json.loads((part / "config.json").read_text())
    assert saved["training"]["episodes"] == 6 and saved["quantizer"]["params"]["dim"] == 2
    final = json.loads((part / "final_eval.json").read_text())
    assert final["episodes"] == 6 and len(final["per_start"]) == 2
    assert set(final["summary"]) >= {"success_rate", "mean_full_return"}


def test_resume_refuses_a_different_config(tmp_path):
    train(load_config("grid", TINY[:4]), tmp_path, progress=False, stop_after=1)
    with pytest.raises(CheckpointError, match="different config"):
        train(load_config("grid", TINY[:4] + ["agent.alpha=0.3"]), tmp_path, progress=False)


@pytest.mark.parametrize("content", [b"", b"not a zip file at all", b"PK\x03\x04truncated"])
def test_corrupt_checkpoint_names_the_file(tmp_path, content):
    ckpt = tmp_path / CHECKPOINT
    ckpt.write_bytes(content)
    with pytest.raises(CheckpointError) as err:
        train(load_config("grid", TINY[:4]), tmp_path, progress=False)
    assert str(ckpt) in str(err.value)
    assert ckpt.read_bytes() == content  # left untouched
    assert not (tmp_path / "curve.csv").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp files


def test_truncated_real_checkpoint(tmp_path):
    train(load_config("grid", TINY[:4]), tmp_path / "run", progress=False, stop_after=2)
    ckpt = tmp_path / "run" / CHECKPOINT
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match=str(ckpt)):
        load_checkpoint(ckpt)


def _hall(path, text=None):
    from camp_mujoco.resources import data_dir

    path.write_text(text or (data_dir() / "open_hall.toml").read_text())
    return path


def test_resume_refuses_an_edited_scenario(tmp_path):
    """Issue #15 item 1: the resume check compared the scenario's path, not its content."""
    hall = _hall(tmp_path / "hall.toml")
    out = tmp_path / "run"
    train(load_config("grid", TINY[:4] + [f'env.scenario="{hall}"']), out, progress=False,
          stop_after=1)
    _, state = load_checkpoint(out / CHECKPOINT)
    assert len(state["scenario_hash"]) == 64
    before = (out / CHECKPOINT).read_bytes()
    hall.write_text(hall.read_text().replace("seed = 11", "seed = 12"))
    with pytest.raises(CheckpointError, match="other content"):
        train(load_config("grid", TINY[:4] + [f'env.scenario="{hall}"']), out, progress=False)
    assert (out / CHECKPOINT).read_bytes() == before


def test_resume_accepts_a_moved_scenario(tmp_path):
    first = _hall(tmp_path / "hall.toml")
    out = tmp_path / "run"
    train(load_config("grid", TINY[:4] + [f'env.scenario="{first}"']), out, progress=False,
          stop_after=1)
    moved = _hall(tmp_path / "moved.toml", "# a comment\n" + first.read_text())
    final = train(load_config("grid", TINY[:4] + [f'env.scenario="{moved}"']), out,
                  progress=False)
    assert final["episodes"] == 6


def _with_state(path, **fields):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    state = json.loads(str(arrays["training_state"][()]))
    state.update(fields)
    arrays["training_state"] = np.array(json.dumps(state))
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


@pytest.mark.parametrize("fields, message", [
    ({"config": ["grid"]}, "config must be a table of tables"),
    ({"episode": float("inf")}, "episode = inf"),
    ({"episode": -1}, "episode = -1"),
    ({"curve": "rows"}, "curve must be a list"),
    ({"counters": {"train_decisions": 1, "train_wall_s": float("nan"), "wall_s": 0.0,
                   "returns_since_eval": []}}, "train_wall_s = nan"),
    ({"scenario_hash": 7}, "scenario_hash must be a string"),
])
def test_tampered_training_state_is_refused(tmp_path, fields, message):
    """Issue #15 item 9: training states with a list as config or episodes=Infinity."""
    train(load_config("grid", TINY[:4]), tmp_path, progress=False, stop_after=1)
    _with_state(tmp_path / CHECKPOINT, **fields)
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(tmp_path / CHECKPOINT)
    with pytest.raises(CheckpointError, match=message):
        train(load_config("grid", TINY[:4]), tmp_path, progress=False)


@pytest.fixture(scope="module")
def thesis_agent(tmp_path_factory):
    out = tmp_path_factory.mktemp("thesis")
    train(load_config("grid", TINY[:4]), out, progress=False)
    return out / FINAL_AGENT


@pytest.mark.parametrize("scenario, message", [("long_hall", "another hall"),
                                               ("open_hall", "other content")])
def test_checkpoint_refuses_another_hall_in_video_and_record(thesis_agent, scenario, message):
    """Issue #15 item 5: a thesis (40 x 40) agent ran on long_hall (60 x 15) without error."""
    from camp_mujoco.recording.rollout import make_policy

    with pytest.raises(CheckpointError, match=message):
        make_policy(checkpoint=thesis_agent, scenario=scenario, backend="kinematic")
    spec = make_policy(checkpoint=thesis_agent, scenario="thesis", backend="kinematic")
    spec.env.close()


def test_eval_refuses_a_training_state_naming_another_scenario(thesis_agent, tmp_path, capsys):
    from camp_mujoco.cli import main

    ckpt = tmp_path / "agent.npz"
    ckpt.write_bytes(thesis_agent.read_bytes())
    with np.load(ckpt, allow_pickle=False) as data:
        state = json.loads(str(data["training_state"][()]))
    state["config"]["env"]["scenario"] = "open_hall"
    _with_state(ckpt, config=state["config"])
    assert main(["eval", "--checkpoint", str(ckpt), "--starts", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(ckpt) in err and "other content" in err


def test_resume_removes_temporaries_of_a_killed_checkpoint_write(tmp_path):
    """Issue #15 item 7: kill -9 during a checkpoint write left nested temp files."""
    import subprocess
    import sys

    train(load_config("grid", TINY[:4]), tmp_path, progress=False, stop_after=1)
    script = ("import os, sys\n"
              "from camp_mujoco.files.atomic import atomic_path\n"
              "with atomic_path(sys.argv[1]) as tmp:\n"
              "    tmp.write_bytes(b'x' * 1000)\n"
              "    with atomic_path(tmp) as inner:\n"
              "        inner.write_bytes(b'y' * 1000)\n"
              "        os._exit(9)\n")
    proc = subprocess.run([sys.executable, "-c", script, str(tmp_path / CHECKPOINT)])
    assert proc.returncode == 9
    left = sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("."))
    assert len(left) == 2 and left[0].startswith("..checkpoint.npz.")  # the nested one
    final = train(load_config("grid", TINY[:4]), tmp_path, progress=False)
    assert final["episodes"] == 6
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_masked_learner_trains_on_the_lidar_mask(tmp_path):
    """``agent.use_action_mask`` with ``env.kwargs.action_mask``: the training loop passes
    the env's lidar masks (info) and the greedy evaluation reads ``action_masks()``; a
    near-untrained masked agent does not collide. Without the env's mask it is a
    ConfigError naming the key to set."""
    from camp_mujoco.experiments.config import ConfigError

    masked = TINY[:4] + ["agent.use_action_mask=true"]
    final = train(load_config("grid", masked + ["env.kwargs.action_mask=true"]),
                  tmp_path / "masked", progress=False)
    assert final["summary"]["collision_rate"] == 0.0
    assert not any(s["collision"] for s in final["per_start"])
    with pytest.raises(ConfigError, match="env.kwargs.action_mask = true"):
        train(load_config("grid", masked), tmp_path / "unmasked", progress=False)


@pytest.mark.parametrize("path", ["per_sample", "batched"])
def test_curve_evaluations_in_the_vector_env_equal_the_single_env(tmp_path, monkeypatch, path):
    """The curve's evaluations run in a native vector env (`curve_evaluation`); with that
    switched off every curve number is the same.
    (The rows' returns differ from each other: the policy changes between evaluations;
    `test_evaluation` covers arrivals, collisions and handovers.)"""
    from camp_mujoco.experiments import training
    from camp_mujoco.experiments.batched_training import train_batched

    overrides = ["training.episodes=30", "training.eval_every=5", "training.eval_starts=4",
                 "training.checkpoint_every=0", 'env.scenario="open_hall"']
    config = load_config("grid", overrides)

    def run(out):
        if path == "batched":
            return train_batched(config, out, 4, progress=False)
        return train(config, out, progress=False)

    calls = []
    real = training.evaluate_vector
    monkeypatch.setattr(training, "evaluate_vector", lambda *a: calls.append(1) or real(*a))
    fast = run(tmp_path / "vector")
    assert len(calls) == 6  # one per curve row
    monkeypatch.setattr(training, "_curve_in_vector_env", lambda config, agent: False)
    slow = run(tmp_path / "single")
    assert len(calls) == 6
    assert _curve(tmp_path / "vector" / "curve.csv") == _curve(tmp_path / "single" / "curve.csv")
    assert fast["summary"] == slow["summary"]
