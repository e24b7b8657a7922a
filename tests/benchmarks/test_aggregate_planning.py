"""benchmarks/aggregate_planning.py: value iteration on a hand model, the sampled model's
shapes and rows, the learnt column reproduces the stored run, a run that does not is
refused."""

import json

import numpy as np
import pytest

from camp_mujoco.experiments.config import config_from_dict
from camp_mujoco.experiments.stored_run import StoredRunMismatch
from camp_mujoco.experiments.training import FINAL_AGENT, load_checkpoint, make_env


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("aggregate_planning")


@pytest.fixture(scope="module")
def run(train_tiny):
    return train_tiny("grid", 10, 2, ["quantizer.params.bins=[3, 3]"])


def test_value_iteration_solves_a_two_state_chain(script):
    # state 0: action 0 stays (reward -1), action 1 moves to state 1 (reward 0);
    # state 1: both actions terminate with reward 10 (rows of P sum to 0)
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = 1.0
    P[0, 1, 1] = 1.0
    R = np.array([[-1.0, 0.0], [10.0, 10.0]])
    Q = script.value_iteration(P, R, 0.9)
    np.testing.assert_allclose(Q[1], [10.0, 10.0])
    np.testing.assert_allclose(Q[0], [-1.0 + 0.9 * 9.0, 9.0], atol=1e-8)


def test_the_learnt_column_is_the_stored_run_and_the_model_is_a_sub_distribution(script, run):
    row = script.plan_run(run, per_cell=2, seed=1)
    stored = json.loads((run / "final_eval.json").read_text())["summary"]
    assert row["agent"] == (stored["success_rate"], stored["mean_full_return"])
    assert 0.0 <= row["planned"][0] <= 1.0 and 0.0 <= row["agreement"] <= 1.0
    agent, state = load_checkpoint(run / FINAL_AGENT)
    env = make_env(config_from_dict(state["config"]))
    P, R, sampled = script.sampled_model(agent, env, 2, np.random.default_rng(0))
    assert P.shape == (9, 8, 9) and R.shape == sampled.shape == (9, 8)
    rows = P.sum(axis=2)
    assert np.all(rows[sampled] <= 1.0 + 1e-12) and np.all(rows[~sampled] == 0.0)
    assert sampled.any()


def test_a_run_that_does_not_reproduce_is_refused(script, run, tampered_copy):
    with pytest.raises(StoredRunMismatch, match="another env, scenario or code"):
        script.plan_run(tampered_copy(run), per_cell=1)
