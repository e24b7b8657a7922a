"""Batched training loop: the record and files of ``train``, seeded, resumable exactly."""

import csv
import json

import numpy as np
import pytest

from camp_mujoco.agents import CheckpointError, HybridQAgent
from camp_mujoco.cli import main
from camp_mujoco.experiments.batched_training import train_batched
from camp_mujoco.experiments.config import ConfigError, load_config
from camp_mujoco.experiments.training import CHECKPOINT, FINAL_AGENT, load_checkpoint, train

TINY = ["training.episodes=14", "training.eval_every=5", "training.eval_starts=2",
        "training.checkpoint_every=4"]
SMALL = {"oda": ["quantizer.params.K_max=12", "quantizer.params.max_level_steps=40",
                 "quantizer.params.T_min=20.0"],
         "voda": ["quantizer.params.K_max=30", "quantizer.params.anneal_K_max=4",
                  "quantizer.params.max_level_steps=40", "quantizer.params.T_min=20.0"],
         "voda_loop": ["quantizer.params.K_max=30", "quantizer.params.anneal_K_max=4",
                       "quantizer.params.loop_reserve=10", "quantizer.params.max_level_steps=40",
                       "quantizer.params.T_min=20.0", "agent.loop_patience=2",
                       "agent.loop_tol=0.6", "agent.epsilon=0.1", "agent.epsilon_min=0.1"],
         "grid": ["quantizer.params.bins=[4, 4]"]}


def _config(name, *extra):
    return load_config(name, TINY + SMALL[name] + list(extra))
WALL = ("train_wall_s", "wall_s", "decisions_per_s")


def _curve(path):
    with open(path) as f:
        return [{k: v for k, v in row.items() if k not in WALL} for row in csv.DictReader(f)]


def test_batched_run_writes_what_train_writes(tmp_path):
    config = _config("oda")
    single = train(config, tmp_path / "single", progress=False)
    batched = train_batched(config, tmp_path / "batched", 4, progress=False)
    assert set(batched) == set(single) | {"n_envs"} and batched["n_envs"] == 4
    assert batched["episodes"] == 14 and len(batched["per_start"]) == 2
    assert batched["per_start"][0]["start"] == single["per_start"][0]["start"]  # same starts
    for name in ("agent.npz", "checkpoint.npz", "curve.csv", "final_eval.json",
                 "final_trajectories.npz", "config.json"):
        assert (tmp_path / "batched" / name).is_file()
    rows = _curve(tmp_path / "batched" / "curve.csv")
    assert list(rows[0]) == list(_curve(tmp_path / "single" / "curve.csv")[0])
    assert len(rows) == 2 and int(rows[0]["episode"]) >= 5      # crossed 5 and 10
    agent = HybridQAgent.load(tmp_path / "batched" / FINAL_AGENT)
    assert agent.episodes == 14 and agent.steps == batched["train_decisions"]
    assert json.loads((tmp_path / "batched" / "config.json").read_text())["n_envs"] == 4


def test_one_robot_is_the_per_sample_loop_number_for_number(tmp_path):
    # the grid does not move (vq_every = 0), so with N = 1 every draw and every update is
    # the per-sample one: the batched loop adds nothing of its own
    config = _config("grid", "training.episodes=8", "agent.epsilon_decay=0.7")
    single = train(config, tmp_path / "single", progress=False)
    batched = train_batched(config, tmp_path / "batched", 1, progress=False)
    a = HybridQAgent.load(tmp_path / "single" / FINAL_AGENT)
    b = HybridQAgent.load(tmp_path / "batched" / FINAL_AGENT)
    np.testing.assert_array_equal(a.q_table, b.q_table)
    np.testing.assert_array_equal(a.visit_counts, b.visit_counts)
    assert a.rng.bit_generator.state == b.rng.bit_generator.state
    assert single["per_start"] == batched["per_start"]
    assert single["train_decisions"] == batched["train_decisions"]
    assert _curve(tmp_path / "single" / "curve.csv") == _curve(tmp_path / "batched" / "curve.csv")


def test_same_seed_same_numbers_and_another_seed_differs(tmp_path):
    runs = [train_batched(_config("voda", f"training.seed={s}"), tmp_path / f"r{i}", 3,
                          progress=False) for i, s in enumerate((0, 0, 1))]
    a, b, c = (HybridQAgent.load(tmp_path / f"r{i}" / FINAL_AGENT) for i in range(3))
    np.testing.assert_array_equal(a.q_table, b.q_table)
    np.testing.assert_array_equal(a.quantizer.mu, b.quantizer.mu)
    assert runs[0]["per_start"] == runs[1]["per_start"]
    assert _curve(tmp_path / "r0" / "curve.csv") == _curve(tmp_path / "r1" / "curve.csv")
    assert runs[0]["train_decisions"] != runs[2]["train_decisions"] or \
        not np.array_equal(a.q_table, c.q_table)


@pytest.mark.parametrize("name", ["oda", "voda", "voda_loop", "grid"])
def test_resume_mid_episode_equals_uninterrupted(tmp_path, name):
    config = _config(name)
    full = train_batched(config, tmp_path / "full", 5, progress=False)
    part = tmp_path / "part"
    assert train_batched(config, part, 5, progress=False, stop_after=6) == {}
    agent, state = load_checkpoint(part / CHECKPOINT)
    in_flight = [len(a) for a in state["batched"]["robots"]["actions"]]
    assert 6 <= agent.episodes < 14 and max(in_flight) > 0  # stopped with episodes running
    resumed = train_batched(config, part, 5, progress=False)
    a = HybridQAgent.load(tmp_path / "full" / FINAL_AGENT)
    b = HybridQAgent.load(part / FINAL_AGENT)
    np.testing.assert_array_equal(a.q_table, b.q_table)
    np.testing.assert_array_equal(a.visit_counts, b.visit_counts)
    np.testing.assert_array_equal(a.quantizer.mu, b.quantizer.mu)
    assert a.rng.bit_generator.state == b.rng.bit_generator.state
    if name == "voda_loop":  # settings under which cycles split, before and after the stop
        assert agent.quantizer.n_loop_splits < a.quantizer.n_loop_splits == b.quantizer.n_loop_splits
        assert any(len(h.states) > 1 for h in agent._robot_loops.values())
    assert _curve(tmp_path / "full" / "curve.csv") == _curve(part / "curve.csv")
    assert full["per_start"] == resumed["per_start"]
    assert full["train_decisions"] == resumed["train_decisions"]


def test_checkpoints_of_one_path_do_not_resume_in_the_other(tmp_path):
    config = _config("grid")
    train_batched(config, tmp_path / "b", 3, progress=False, stop_after=2)
    with pytest.raises(CheckpointError, match="--batched 3"):
        train_batched(config, tmp_path / "b", 4, progress=False)
    with pytest.raises(CheckpointError, match="--batched"):
        train(config, tmp_path / "b", progress=False)
    train(config, tmp_path / "s", progress=False, stop_after=1)
    with pytest.raises(CheckpointError, match="without --batched"):
        train_batched(config, tmp_path / "s", 3, progress=False)


def test_envs_and_options_without_a_batched_form_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="env.id"):
        train_batched(_config("grid", 'env.id="camp_mujoco/CampNavMujoco-v0"'),
                      tmp_path / "m", 2, progress=False)
    with pytest.raises(ConfigError, match="env.kwargs"):
        train_batched(_config("grid", "env.kwargs.action_mask=true"),
                      tmp_path / "k", 2, progress=False)
    with pytest.raises(ValueError, match="hold_action"):
        train_batched(_config("grid", "agent.hold_action=true"),
                      tmp_path / "h", 2, progress=False)
    assert not (tmp_path / "h" / CHECKPOINT).exists()


def test_camp_train_batched(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--config", "grid", "--out", str(out), "--batched", "3",
            "--set", "training.episodes=4", "--set", "training.eval_every=2",
            "--set", "training.eval_starts=2", "--set", "quantizer.params.bins=[4,4]"]
    assert main(args) == 0
    assert "3 parallel episodes" in capsys.readouterr().out
    assert json.loads((out / "final_eval.json").read_text())["n_envs"] == 3
    assert main(["eval", "--checkpoint", str(out / "agent.npz"), "--starts", "2"]) == 0
    with pytest.raises(SystemExit) as exc:
        main(args + ["--batched", "0"])
    assert exc.value.code == 2
