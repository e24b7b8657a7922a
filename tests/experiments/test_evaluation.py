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


def test_path_throughput_reproduces_the_env_link(env):
    """Every decision's re-derived link samples end at the info's own throughput, cover
    the info's samples, and give finite link metrics; a random walk includes collisions."""
    from camp_mujoco.experiments.evaluation import LINK_SUMMARY_FIELDS
    from camp_mujoco.experiments.metrics import episode_metrics
    from camp_mujoco.planners.astar import AStarPolicy

    starts = evaluation_starts(env, 2, 3)
    rng = np.random.default_rng(5)
    runs = [run_episode(env, AStarPolicy(env), starts[0]),
            run_episode(env, lambda obs: int(rng.integers(8)), starts[1], max_steps=60)]
    for infos, _ in runs:
        for info in infos:
            rate = info["path_throughput_mbps"]
            assert rate.shape == info["path_dt_s"].shape
            assert rate[-1] == pytest.approx(info["throughput_mbps"], abs=1e-9)
            assert np.all(rate >= 0.0)
        m = episode_metrics(infos)
        assert np.isfinite(m.mean_throughput_mbps) and m.p5_throughput_mbps <= m.mean_throughput_mbps
        assert m.handover_interruption_s == pytest.approx(0.040 * m.handovers)
    summary = summarize(evaluate(AStarPolicy(env), env, starts[:1]))
    assert all(np.isfinite(summary[k]) for k in LINK_SUMMARY_FIELDS)


def test_path_throughput_rejects_a_foreign_path(env):
    from camp_mujoco.experiments.evaluation import path_throughput_mbps

    start = evaluation_starts(env, 1, 3)[0]
    env.reset(options={"start": start})
    _, _, _, _, info = env.step(0)
    path = env.unwrapped._episode["trail"][-1]
    with pytest.raises(ValueError, match="radio samples"):
        path_throughput_mbps(env, info, path + 3.0)  # 3 m off: other RSRP
    with pytest.raises(ValueError, match="ticks"):
        path_throughput_mbps(env, info, path[: len(path) // 2])


def test_path_throughput_on_the_mujoco_env():
    """The MuJoCo env records its physics paths in the same trail: the same re-derivation."""
    e = gym.make("camp_mujoco/CampNavMujoco-v0", scenario="thesis")
    try:
        start = evaluation_starts(e, 1, 12345)[0]
        infos, _ = run_episode(e, lambda obs: 1, start, max_steps=2)
    finally:
        e.close()
    for info in infos:
        assert info["path_throughput_mbps"][-1] == pytest.approx(info["throughput_mbps"],
                                                                 abs=1e-9)


def _toward_goal(scenario: str):
    """The heading (of 8) nearest the straight line to the goal: collides on a rack or arrives."""
    goal = load_scenario(scenario).layout.goal
    return lambda obs: int(round(np.arctan2(goal.y - obs[1], goal.x - obs[0]) / (np.pi / 4))) % 8


def _shuttle(obs):
    """East on even metres of x, west on odd ones: a cycle that runs to the decision limit."""
    return 0 if int(obs[0]) % 2 == 0 else 4


@pytest.mark.parametrize("scenario", ["open_hall", "thesis"])
@pytest.mark.parametrize("kind", ["toward_goal", "shuttle"])
def test_evaluate_vector_equals_evaluate(scenario, kind):
    """Every metric but the throughput-based ones, bit for bit, over arrivals, collisions,
    handovers and time-outs (the mix is asserted, so the comparison covers each)."""
    from dataclasses import asdict

    from camp_mujoco.experiments.evaluation import evaluate_vector

    limit = 80
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario, max_episode_steps=limit)
    vec = gym.make_vec("camp_mujoco/CampNav-v0", num_envs=6, scenario=scenario,
                       vectorization_mode="vector_entry_point", max_episode_steps=limit)
    starts = evaluation_starts(env, 6, 3)
    one = _toward_goal(scenario) if kind == "toward_goal" else _shuttle
    seen = []
    single = evaluate(one, env, starts)
    vector = evaluate_vector(lambda obs: np.array([one(o) for o in obs]), vec, starts)
    assert len(vector) == len(single) == 6
    for a, b in zip(single, vector):
        expected, got = asdict(a), asdict(b)
        for key in ("mean_throughput_mbps", "p5_throughput_mbps", "outage_time_s"):
            assert np.isfinite(expected.pop(key)) and np.isnan(got.pop(key))
        np.testing.assert_equal(got, expected)  # NaN == NaN (relative length of a failure)
        seen.append((a.success, a.collision, a.decisions == limit, a.handovers > 0))
    if kind == "shuttle":
        assert all(timeout for _, _, timeout, _ in seen)
    elif scenario == "open_hall":
        assert any(s[0] for s in seen) and any(s[1] for s in seen)
    else:
        assert any(s[3] for s in seen) and any(s[1] for s in seen)
    # a second call starts afresh from the same starts
    again = evaluate_vector(lambda obs: np.array([one(o) for o in obs]), vec, starts)
    assert [m.full_return for m in again] == [m.full_return for m in vector]
    env.close()


def test_evaluate_vector_needs_one_robot_per_start():
    from camp_mujoco.experiments.evaluation import evaluate_vector

    vec = gym.make_vec("camp_mujoco/CampNav-v0", num_envs=3, scenario="thesis",
                       vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="3 robots but there are 2 starts"):
        evaluate_vector(_shuttle, vec, evaluation_starts("thesis", 2, 0))
