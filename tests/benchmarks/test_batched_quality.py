"""benchmarks/batched_quality.py: tiny end-to-end run, the seed guard, the sequential variant."""

import csv

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import HybridQAgent, make_quantizer


@pytest.fixture(scope="module")
def script(load_benchmark):
    return load_benchmark("batched_quality")


def test_tiny_run_writes_both_paths_and_resumes(script, tmp_path):
    out = tmp_path / "q.md"
    args = ["--methods", "grid_K49", "--scenarios", "open_hall", "--ns", "1,3",
            "--seeds", "1000,1001", "--episodes", "3", "--work-dir", str(tmp_path / "w"),
            "--out", str(out)]
    assert script.main(args) == 0
    text = out.read_text()
    assert "| grid_K49 | open_hall | 1 | 2 |" in text and "| grid_K49 | open_hall | 3 | 2 |" in text
    with open(out.with_suffix(".csv")) as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["n"], r["seed"]) for r in rows) == [("1", "1000"), ("1", "1001"),
                                                        ("3", "1000"), ("3", "1001")]
    first = out.with_suffix(".csv").read_text()
    assert script.main(args) == 0  # read back from the work dir: the same numbers
    assert out.with_suffix(".csv").read_text() == first


@pytest.mark.parametrize("bad", [["--seeds", "1000,5"], ["--eval-seed", "12345"]])
def test_reported_seeds_are_refused(script, tmp_path, bad):
    with pytest.raises(SystemExit) as exc:
        script.main(["--out", str(tmp_path / "q.md"), *bad])
    assert exc.value.code == 2
    assert not (tmp_path / "q.md").exists()


def _grid_agent(seed=3):
    box = spaces.Box(np.zeros(2, np.float32), np.full(2, 10.0, np.float32))
    quantizer = make_quantizer("grid", low=[0.0, 0.0], high=[10.0, 10.0], bins=[3, 3])
    return HybridQAgent(box, spaces.Discrete(4), quantizer, vq_every=0, alpha_decay=0.9,
                        seed=seed)


def test_sequential_updates_are_observe_in_row_order(script):
    rng = np.random.default_rng(0)
    obs, nxt = rng.uniform(0, 10, (6, 2)), rng.uniform(0, 10, (6, 2))
    act, rew = rng.integers(0, 4, 6), rng.normal(size=6)
    term = np.array([False, True, False, False, True, False])
    episode = np.array([0, 3, 3, 1, 7, 2])
    a, b = _grid_agent(), _grid_agent()
    td = script.sequential_learn_batch(a, obs, act, rew, nxt, term, episode=episode)
    alphas = b.schedules(episode)[1]
    for i in range(6):
        b.alpha = float(alphas[i])
        assert td[i] == b.observe(obs[i], int(act[i]), float(rew[i]), nxt[i], bool(term[i]))
    np.testing.assert_array_equal(a.q_table, b.q_table)
    assert a.alpha == b.alpha0  # restored
    one, two = _grid_agent(), _grid_agent()  # one transition: the batched update itself
    script.sequential_learn_batch(one, obs[:1], act[:1], rew[:1], nxt[:1], term[:1], episode[:1])
    two.learn_batch(obs[:1], act[:1], rew[:1], nxt[:1], term[:1], episode=episode[:1])
    np.testing.assert_array_equal(one.q_table, two.q_table)


def test_sequential_updates_refuse_a_moving_quantizer(script):
    box = spaces.Box(np.zeros(2, np.float32), np.full(2, 10.0, np.float32))
    agent = HybridQAgent(box, spaces.Discrete(4), make_quantizer("oda", dim=2, K_max=4), seed=0)
    with pytest.raises(ValueError, match="vq_every = 0"):
        script.sequential_learn_batch(agent, np.zeros((1, 2)), [0], [0.0], np.zeros((1, 2)), [False])
