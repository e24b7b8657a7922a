"""benchmarks/return_avoiding.py: greedy until a return, then the best action not taken
there; the greedy column reproduces the stored run, and a run that does not is refused."""

import json

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import HybridQAgent, make_quantizer
from camp_mujoco.experiments.stored_run import StoredRunMismatch


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("return_avoiding")


@pytest.fixture(scope="module")
def run(train_tiny):
    return train_tiny("grid", 10, 3, ["quantizer.params.bins=[4, 4]"])


def _agent():
    box = spaces.Box(np.zeros(2, np.float32), np.full(2, 4.0, np.float32))
    q = make_quantizer("grid", low=[0, 0], high=[4, 4], bins=[2, 2])
    agent = HybridQAgent(box, spaces.Discrete(3), q, seed=0)
    agent.q_table[:] = [3.0, 2.0, 1.0]
    return agent


def test_greedy_until_a_return_then_the_best_action_not_taken_there(script):
    policy = script.ReturnAvoidingGreedy(_agent(), tol_m=0.5)
    assert policy(np.array([0.5, 0.5])) == 0          # greedy
    assert policy(np.array([0.8, 0.5])) == 0          # near, but the last decision: no return
    assert policy(np.array([1.5, 1.5])) == 0          # elsewhere: greedy
    assert policy(np.array([0.6, 0.6])) == 1          # back near (0.5, 0.5): 0 is banned
    assert policy(np.array([3.5, 3.5])) == 0          # elsewhere again
    assert policy(np.array([0.55, 0.5])) == 2         # back: now 0 and 1 were taken near here
    assert policy(np.array([3.4, 3.5])) == 1          # back near (3.5, 3.5), left with 0
    assert policy(np.array([0.5, 0.52])) == 0         # all three banned: greedy again


def test_the_greedy_column_is_the_stored_run(script, run):
    row = script.evaluate_run(run)
    stored = json.loads((run / "final_eval.json").read_text())["summary"]
    assert row["greedy"] == (stored["success_rate"], stored["mean_full_return"])
    assert 0.0 <= row["avoiding"][0] <= 1.0
    text = script.table([row])
    assert f"| {row['scenario']} | 1 |" in text and "mean over scenarios" in text


def test_a_run_that_does_not_reproduce_is_refused(script, run, tampered_copy):
    with pytest.raises(StoredRunMismatch, match="another env, scenario or code"):
        script.evaluate_run(tampered_copy(run))


def test_inertia_keeps_a_near_best_action_and_drops_a_poor_one(script):
    agent = _agent()
    policy = script.InertiaGreedy(agent, delta=1.0)
    assert policy(np.array([0.5, 0.5])) == 0          # no previous action: greedy
    agent.q_table[3] = [2.5, 3.0, 0.0]                # cell (1, 1): action 0 is 0.5 below the best
    assert policy(np.array([3.5, 3.5])) == 0          # kept
    agent.q_table[3] = [1.5, 3.0, 0.0]                # now 1.5 below: greedy again
    assert policy(np.array([3.5, 3.5])) == 1
    assert script.InertiaGreedy(agent, delta=0.0)(np.array([3.5, 3.5])) == 1
    with pytest.raises(ValueError, match="delta"):
        script.InertiaGreedy(agent, delta=-1.0)


def test_the_command_line_runs_the_inertia_policy_and_refuses_a_negative_delta(script, run,
                                                                              capsys):
    assert script.main(["--policy", "inertia", "--delta", "1", str(run)]) == 0
    out = capsys.readouterr().out
    assert "| scenario | runs | greedy | inertia (delta 1) |" in out and ": greedy " in out
    with pytest.raises(SystemExit):
        script.main(["--policy", "inertia", "--delta", "-1", str(run)])
