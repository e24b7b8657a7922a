"""benchmarks/soft_greedy.py: T = 0 is the stored greedy policy, T -> 0 tends to it, and a
run that does not reproduce is refused."""

import json

import pytest

from camp_mujoco.experiments.config import load_config
from camp_mujoco.experiments.training import train


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("soft_greedy")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("soft") / "run"
    train(load_config("voda", ["training.episodes=12", "training.eval_every=0",
                               "training.eval_starts=3", "training.checkpoint_every=0",
                               "quantizer.params.K_max=20", "quantizer.params.anneal_K_max=4",
                               "quantizer.params.max_level_steps=40",
                               "quantizer.params.T_min=20.0"]), out, progress=False)
    return out


def test_zero_and_near_zero_temperature_are_the_greedy_policy(script, run):
    row = script.evaluate_run(run, [0.0, 1e-9, 4.0])
    stored = json.loads((run / "final_eval.json").read_text())["summary"]
    assert row[0.0] == (stored["success_rate"], stored["mean_full_return"])
    assert row[1e-9] == row[0.0]  # the Gibbs weights of the nearest codevector -> 1
    text = script.table([row], [0.0, 1e-9, 4.0])
    assert "| voda |" not in text and f"| {row['scenario']} | 1 |" in text


def test_a_run_that_does_not_reproduce_is_refused(script, run, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    final = json.loads((copy / "final_eval.json").read_text())
    final["summary"]["mean_full_return"] += 1.0
    (copy / "final_eval.json").write_text(json.dumps(final))
    with pytest.raises(SystemExit, match="another env, scenario or code"):
        script.evaluate_run(copy, [0.0])


def test_negative_temperatures_are_usage_errors(script, run, capsys):
    with pytest.raises(SystemExit):
        script.main([str(run), "--temperatures", "0,-1"])
    assert "--temperatures must be finite and >= 0" in capsys.readouterr().err
