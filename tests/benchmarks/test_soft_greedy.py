"""benchmarks/soft_greedy.py: T = 0 is the stored greedy policy, T -> 0 tends to it, and a
run that does not reproduce is refused."""

import json

import pytest

from camp_mujoco.experiments.stored_run import StoredRunMismatch


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("soft_greedy")


@pytest.fixture(scope="module")
def run(train_tiny):
    return train_tiny("voda", 12, 3, ["quantizer.params.K_max=20", "quantizer.params.anneal_K_max=4",
                                       "quantizer.params.max_level_steps=40",
                                       "quantizer.params.T_min=20.0"])


def test_zero_and_near_zero_temperature_are_the_greedy_policy(script, run):
    row = script.evaluate_run(run, [0.0, 1e-9, 4.0])
    stored = json.loads((run / "final_eval.json").read_text())["summary"]
    assert row[0.0] == (stored["success_rate"], stored["mean_full_return"])
    assert row[1e-9] == row[0.0]  # the Gibbs weights of the nearest codevector -> 1
    text = script.table([row], [0.0, 1e-9, 4.0])
    assert "| voda |" not in text and f"| {row['scenario']} | 1 |" in text


def test_a_run_that_does_not_reproduce_is_refused(script, run, tampered_copy):
    with pytest.raises(StoredRunMismatch, match="another env, scenario or code"):
        script.evaluate_run(tampered_copy(run), [0.0])


def test_negative_temperatures_are_usage_errors(script, run, capsys):
    with pytest.raises(SystemExit):
        script.main([str(run), "--temperatures", "0,-1"])
    assert "--temperatures must be finite and >= 0" in capsys.readouterr().err
