"""Deep-RL baselines: options, tracks, benchmark specs; a tiny real run with SB3 if present."""

import json

import numpy as np
import pytest

from camp_mujoco.experiments.benchmark import build_specs, write_tables, aggregate
from camp_mujoco.experiments.deep_rl import (DEEP_RL_METHODS, DeepRLError, ScaledObservation,
                                             deep_rl_options, make_env, track_of)
from camp_mujoco.experiments.sweep import RunSpec, check_specs, run_sweep


def test_options_defaults_and_overrides():
    assert deep_rl_options("dqn", ()) == {"total_steps": 300_000, "observe_scan": False,
                                          "eval_starts": 10, "eval_seed": 12345}
    got = deep_rl_options("maskable_ppo", ("deep_rl.total_steps=500",
                                           "deep_rl.observe_scan=true",
                                           "training.eval_starts=3", "training.eval_seed=0"))
    assert got == {"total_steps": 500, "observe_scan": True, "eval_starts": 3, "eval_seed": 0}


@pytest.mark.parametrize("override, message", [
    ("deep_rl.steps=5", "unknown override 'deep_rl.steps=5'"),
    ("deep_rl.total_steps=0", "deep_rl.total_steps must be an integer >= 1, got '0'"),
    ("deep_rl.total_steps=1.5", "deep_rl.total_steps must be an integer >= 1"),
    ("deep_rl.observe_scan=1", "deep_rl.observe_scan must be true or false"),
    ("training.eval_seed=-1", "training.eval_seed must be an integer >= 0"),
    ("training.eval_starts=x", "bad value in 'training.eval_starts=x'"),
])
def test_bad_overrides_name_the_key(override, message):
    with pytest.raises(DeepRLError) as err:
        deep_rl_options("dqn", (override,))
    assert message in str(err.value)
    # the sweep checks them before anything runs
    with pytest.raises(DeepRLError):
        check_specs([RunSpec("dqn", "open_hall", 0, (override,), "dqn")])


def test_tracks():
    assert [track_of(m) for m in DEEP_RL_METHODS] == ["blind", "blind", "masked"]
    assert track_of("oda") == "blind" and track_of("grid_K121") == "blind"
    assert track_of("masked_oda") == "masked" and track_of("grid_K121_masked") == "masked"


def test_benchmark_specs_for_deep_rl():
    specs = build_specs(["thesis"], ["dqn", "maskable_ppo", "oracle"], seeds=2, episodes=10,
                        eval_starts=4, reward_variants=False, deep_rl_steps=1234)
    deep = [s for s in specs if s.method in DEEP_RL_METHODS]
    assert [(s.method, s.seed) for s in deep] == [("dqn", 0), ("dqn", 1), ("maskable_ppo", 0),
                                                   ("maskable_ppo", 1)]
    assert all(s.overrides == ("deep_rl.total_steps=1234", "training.eval_starts=4")
               for s in deep)
    assert len({s.key for s in specs}) == len(specs)
    check_specs(specs)


def test_results_table_reports_the_track(tmp_path):
    def record(method, ret):
        summary = {"mean_full_return": ret, "success_rate": 1.0, "mean_handovers": 0.0,
                   "mean_rsrp_dbm": -80.0}
        return {"key": method, "scenario": "thesis", "label": method, "method": method,
                "seed": 0, "summary": summary}

    records = [record("dqn", 10.0), record("maskable_ppo", 20.0)]
    write_tables(records, aggregate(records), tmp_path, "camp benchmark")
    text = (tmp_path / "results.md").read_text()
    assert "| thesis | dqn | blind |" in text and "| thesis | maskable_ppo | masked |" in text


def test_scaled_observation_maps_bounds_to_unit_box():
    env = make_env("open_hall", observe_scan=True)
    assert isinstance(env, ScaledObservation)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (2 + 32,)
    assert env.observation_space.contains(obs)
    u = env.unwrapped
    x, y, _ = u.backend.pose
    assert obs[0] == pytest.approx(2 * x / u.layout.width - 1, abs=1e-6)
    assert env.action_masks().dtype == bool


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dqn", "maskable_ppo"])
def test_tiny_deep_rl_run_through_the_sweep(tmp_path, method):
    """The real SB3 algorithm end to end at a tiny budget: trained, saved, evaluated on the
    fixed starts with the full reward; the masked policy never picks a blocked heading, so
    its greedy episodes never collide."""
    pytest.importorskip("sb3_contrib")
    spec = RunSpec(method, "open_hall", 0, ("deep_rl.total_steps=300",
                                            "training.eval_starts=2"), method)
    result = run_sweep([spec], tmp_path, backend="serial", progress=False)
    record = result["results"][0]
    assert record["track"] == ("masked" if method == "maskable_ppo" else "blind")
    assert record["total_steps"] == 300 and len(record["per_start"]) == 2
    assert (tmp_path / "work" / spec.key / "model.zip").is_file()
    assert set(record["summary"]) >= {"success_rate", "iqm_full_return", "collision_rate"}
    if method == "maskable_ppo":
        assert record["summary"]["collision_rate"] == 0.0
    stored = json.loads((tmp_path / "runs" / f"{spec.key}.json").read_text())
    assert stored["per_start"] == record["per_start"]


def test_missing_extra_is_a_clear_error(monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_sb3(name, *args, **kwargs):
        if name.startswith(("stable_baselines3", "sb3_contrib", "torch")):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_sb3)
    from camp_mujoco.experiments.deep_rl import _import_sb3

    with pytest.raises(DeepRLError, match=r"camp-mujoco\[sb3\]"):
        _import_sb3()
