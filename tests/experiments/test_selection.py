"""Policy selection on validation starts (`camp_mujoco.experiments.selection`)."""

import json

import numpy as np
import pytest

from camp_mujoco.agents import CheckpointError, HybridQAgent
from camp_mujoco.experiments.batched_training import check_batched_config
from camp_mujoco.experiments.benchmark import METHODS, SELECT_OVERRIDES, build_specs
from camp_mujoco.experiments.config import ConfigError, load_config
from camp_mujoco.experiments.evaluation import evaluate, evaluation_starts, summarize
from camp_mujoco.experiments.selection import SELECTED
from camp_mujoco.experiments.sweep import SweepError
from camp_mujoco.experiments.training import (CHECKPOINT, FINAL_AGENT, greedy_policy,
                                              load_checkpoint, make_env, train)

SELECT = ["training.episodes=12", "training.eval_every=0", "training.eval_starts=3",
          "training.checkpoint_every=4", "training.select_starts=3", "training.select_every=3",
          "quantizer.params.bins=[5, 5]"]


def _validation_return(config, agent):
    env = make_env(config)
    starts = evaluation_starts(env, config.training.select_starts, config.training.select_seed)
    return summarize(evaluate(greedy_policy(agent, env), env, starts))["mean_full_return"]


def test_the_run_ends_with_the_best_validated_agent(tmp_path):
    config = load_config("grid", SELECT)
    final = train(config, tmp_path, progress=False)
    state = load_checkpoint(tmp_path / CHECKPOINT)[1]["selection"]
    history = state["history"]
    assert [h[0] for h in history] == [3, 6, 9, 12]
    best = max(h[1] for h in history)
    latest_best = max(e for e, r in history if r == best)  # ties: the later agent
    assert (state["best_episode"], state["best_return"]) == (latest_best, best)
    assert final["selected_episode"] == latest_best and final["episodes"] == 12
    assert final["selected_validation_return"] == best
    assert final["validation_starts"] == 3 and final["validation_seed"] == 4321

    chosen = HybridQAgent.load(tmp_path / FINAL_AGENT)
    last = HybridQAgent.load(tmp_path / CHECKPOINT)
    assert chosen.episodes == latest_best and last.episodes == 12
    np.testing.assert_array_equal(chosen.q_table, HybridQAgent.load(tmp_path / SELECTED).q_table)
    # the stored validation return is the chosen agent's, recomputed from scratch
    assert _validation_return(config, chosen) == pytest.approx(best, abs=1e-9)
    # and the final evaluation (the benchmark's starts) is the chosen agent's too
    env = make_env(config)
    starts = evaluation_starts(env, 3, config.training.eval_seed)
    assert summarize(evaluate(greedy_policy(chosen, env), env, starts))["mean_full_return"] == \
        pytest.approx(final["summary"]["mean_full_return"], abs=1e-9)


def test_selection_changes_nothing_the_agent_learns(tmp_path):
    plain = [o for o in SELECT if not o.startswith("training.select")]
    train(load_config("grid", plain), tmp_path / "plain", progress=False)
    train(load_config("grid", SELECT), tmp_path / "select", progress=False)
    a = HybridQAgent.load(tmp_path / "plain" / FINAL_AGENT)
    b = HybridQAgent.load(tmp_path / "select" / CHECKPOINT)  # the last agent
    np.testing.assert_array_equal(a.q_table, b.q_table)
    assert a.rng.bit_generator.state == b.rng.bit_generator.state


def test_resumed_selection_equals_uninterrupted(tmp_path):
    config = load_config("grid", SELECT)
    full = train(config, tmp_path / "full", progress=False)
    part = tmp_path / "part"
    assert train(config, part, progress=False, stop_after=8) == {}
    assert load_checkpoint(part / CHECKPOINT)[1]["selection"]["history"][-1][0] == 6
    resumed = train(config, part, progress=False)
    for key in ("selected_episode", "selected_validation_return", "per_start"):
        assert resumed[key] == full[key]
    np.testing.assert_array_equal(HybridQAgent.load(part / FINAL_AGENT).q_table,
                                  HybridQAgent.load(tmp_path / "full" / FINAL_AGENT).q_table)


def test_a_checkpoint_whose_selected_agent_is_gone_is_refused(tmp_path):
    config = load_config("grid", SELECT)
    train(config, tmp_path, progress=False, stop_after=4)
    (tmp_path / SELECTED).unlink()
    with pytest.raises(CheckpointError, match="selected.npz, which does not exist"):
        train(config, tmp_path, progress=False)


def test_a_tampered_selection_state_is_refused(tmp_path):
    from camp_mujoco.experiments.selection import PolicySelection

    (tmp_path / SELECTED).write_bytes(b"")
    good = {"best_return": 5.0, "best_episode": 6, "history": [[3, 1.0], [6, 5.0]]}
    assert PolicySelection.resume(tmp_path / SELECTED, None, good, "ck").best_episode == 6
    for bad, match in ((dict(good, best_episode=3), "not the best"),
                       (dict(good, history=[[3, float("nan")]]), "finite return"),
                       (dict(good, best_return=None), "disagree"),
                       ({"best_return": 1.0}, "must have the entries")):
        with pytest.raises(CheckpointError, match=match):
            PolicySelection.resume(tmp_path / SELECTED, None, bad, "ck")


def test_config_refuses_validation_on_the_evaluation_starts():
    with pytest.raises(ConfigError, match="training.select_seed.*must differ"):
        load_config("grid", ["training.select_starts=5", "training.select_seed=12345"])
    load_config("grid", ["training.select_seed=12345"])  # selection off: no conflict
    for bad in ("training.select_starts=-1", "training.select_every=0", "training.select_seed=-2"):
        with pytest.raises(ConfigError, match=bad.split("=")[0]):
            load_config("grid", [bad])


def test_batched_training_and_the_batched_benchmark_refuse_selection():
    with pytest.raises(ConfigError, match="training.select_starts.*no batched path"):
        check_batched_config(load_config("grid", ["training.select_starts=5"]))
    with pytest.raises(SweepError, match="policy selection"):
        build_specs(["open_hall"], ["select_voda_K121"], 2, 10, 3, False, n_envs=4)


def test_the_select_track_is_the_replay_track_plus_validation():
    assert {"select_grid_K49", "select_grid_K121", "select_voda_K49", "select_voda_K121"} <= set(METHODS)
    specs = {s.label: s for s in build_specs(["open_hall"], ["select_voda_K121",
                                                            "replay_voda_K121"], 1, 10, 3, False)}
    select, replay = specs["select_voda_K121"], specs["replay_voda_K121"]
    assert set(select.overrides) - set(replay.overrides) == {"training.select_starts=10",
                                                            "training.select_every=50"}
    assert select.key != replay.key
    config = load_config(select.method, list(select.overrides))
    assert config.training.select_starts == 10 and config.agent["q_average"] == 100
    assert set(SELECT_OVERRIDES) <= set(select.overrides)
