"""Evaluation starts are a pure function of (layout, n, seed); rollouts and metrics."""

import gymnasium as gym
import numpy as np
import pytest

import camp_mujoco  # noqa: F401
from camp_mujoco.experiments.evaluation import evaluate, evaluation_starts, run_episode, summarize
from camp_mujoco.scenario import load_scenario


@pytest.fixture(scope="module")
def env():
    e = gym.make("camp_mujoco/CampNav-v0", scenario="thesis")
    yield e
    e.close()


def test_starts_identical_across_calls_and_inputs(env):
    scenario = load_scenario("thesis")
    a = evaluation_starts("thesis", 12, 7)
    b = evaluation_starts(scenario.layout, 12, 7)
    c = evaluation_starts(env, 12, 7)
    assert a == b == c
    assert evaluation_starts("thesis", 12, 8) != a
    assert evaluation_starts("thesis", 5, 7) == a[:5]
    layout = scenario.layout
    xy = np.array([s[:2] for s in a])
    assert not layout.in_collision(xy).any()
    region = layout.start_region
    assert np.all((xy[:, 0] >= region.xmin) & (xy[:, 0] <= region.xmax))
    assert np.all((xy[:, 1] >= region.ymin) & (xy[:, 1] <= region.ymax))
    assert all(-np.pi <= s[2] <= np.pi for s in a)
    with pytest.raises(ValueError):
        evaluation_starts("thesis", 0, 1)


def test_run_episode_and_evaluate(env):
    starts = evaluation_starts(env, 2, 0)
    policy = lambda obs: 2  # noqa: E731  always north: hits the first rack row
    infos, trajectory = run_episode(env, policy, starts[0], max_steps=30)
    assert 1 <= len(infos) <= 30
    assert trajectory.ndim == 2 and trajectory.shape[1] == 2 and len(trajectory) > len(infos)
    np.testing.assert_allclose(trajectory[0], starts[0][:2], atol=1e-6)
    np.testing.assert_allclose(trajectory[-1], infos[-1]["pose"][:2], atol=1e-6)
    metrics = evaluate(policy, env, starts, max_steps=30)
    assert len(metrics) == 2
    again = evaluate(policy, env, starts, max_steps=30)
    assert [m.full_return for m in again] == [m.full_return for m in metrics]
    summary = summarize(metrics)
    assert summary["episodes"] == 2 and 0.0 <= summary["success_rate"] <= 1.0


def test_thin_trajectory_keeps_ends_and_bounds_size():
    from camp_mujoco.experiments.evaluation import thin_trajectory

    xy = np.stack([np.arange(10_001.0), -np.arange(10_001.0)], 1)
    thin = thin_trajectory(xy, max_points=100)
    assert len(thin) <= 100
    np.testing.assert_array_equal(thin[0], xy[0])
    np.testing.assert_array_equal(thin[-1], xy[-1])
    assert np.all(np.diff(thin[:, 0]) > 0)
    np.testing.assert_array_equal(thin_trajectory(xy[:50], 100), xy[:50])


def test_trajectories_round_trip_and_bad_file(tmp_path):
    from camp_mujoco.experiments.evaluation import load_trajectories, save_trajectories

    starts = [(1.0, 2.0, 0.5), (3.0, 4.0, -1.0)]
    tracks = [np.array([[1.0, 2.0], [1.5, 2.5]]), np.array([[3.0, 4.0]])]
    path = tmp_path / "t.npz"
    save_trajectories(path, starts, tracks)
    got_starts, got = load_trajectories(path)
    assert got_starts == starts
    for a, b in zip(got, tracks):
        np.testing.assert_allclose(a, b, atol=1e-6)
    with pytest.raises(ValueError):
        save_trajectories(path, starts, tracks[:1])
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"nope")
    with pytest.raises(ValueError, match=str(bad)):
        load_trajectories(bad)
