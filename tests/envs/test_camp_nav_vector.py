"""The native vector env: robot i equals CampNav-v0 bit for bit; gymnasium's own sync and
async vector envs run CampNav-v0 for 1000+ steps through episode ends."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import camp_mujoco  # noqa: F401
from camp_mujoco.envs.camp_nav_vector import STEP_ONLY_KEYS, CampNavVectorEnv

KINEMATIC = "camp_mujoco/CampNav-v0"


def test_make_vec_vector_entry_point():
    envs = gym.make_vec(KINEMATIC, num_envs=3, vectorization_mode="vector_entry_point",
                        scenario="open_hall", observe_radio=True)
    assert isinstance(envs.unwrapped, CampNavVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.unwrapped.max_episode_steps == 1000  # from the registry
    assert envs.observation_space.shape == (3, 4) and envs.action_space.shape == (3,)
    obs, info = envs.reset(seed=0)
    assert envs.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = envs.step(np.array([0, 2, 4]))
    assert reward.shape == terminated.shape == (3,)
    assert info["path_serving_rsrp_dbm"].shape == (3, 75) and info["pose"].shape == (3, 3)
    envs.close()


def test_gymnasium_default_autoreset_mode_is_next_step():
    """The mode the native env implements is the installed gymnasium's default."""
    envs = gym.make_vec(KINEMATIC, num_envs=1, vectorization_mode="sync")
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    envs.close()


def _goal_policy(obs, rng, layout):
    """80 % the compass heading toward the goal, else random."""
    goal = layout.goal
    toward = np.round(np.arctan2(goal.y - obs[:, 1], goal.x - obs[:, 0]) / (math.pi / 4))
    return np.where(rng.random(len(obs)) < 0.8, toward.astype(int) % 8,
                    rng.integers(8, size=len(obs)))


@pytest.mark.parametrize("scenario", ["thesis", "three_cell"])
def test_each_robot_equals_the_single_env_bit_for_bit(scenario):
    n, steps, limit = 8, 260, 15
    kwargs = dict(scenario=scenario, observe_heading=True, observe_radio=True,
                  max_episode_steps=limit)
    envs = gym.make_vec(KINEMATIC, num_envs=n, vectorization_mode="vector_entry_point",
                        **kwargs)
    singles = [gym.make(KINEMATIC, **kwargs) for _ in range(n)]
    layout, radio_map = envs.unwrapped.layout, envs.unwrapped.radio_map
    # first episodes from the A3 handover band and near the goal, then random starts
    centres = layout.cell_centers().reshape(-1, 2)
    free = ~layout.in_collision(centres)
    band = centres[free & radio_map.handover_region.reshape(-1)]
    near = centres[free & (np.hypot(centres[:, 0] - layout.goal.x,
                                    centres[:, 1] - layout.goal.y) < 5.0)]
    rng = np.random.default_rng(7)
    picks = np.vstack([band[rng.integers(len(band), size=n // 2)],
                       near[rng.integers(len(near), size=n - n // 2)]])
    starts = np.column_stack([picks, rng.uniform(-math.pi, math.pi, n)])
    obs, info = envs.reset(seed=100, options={"start": starts})
    for i, env in enumerate(singles):
        o, _ = env.reset(seed=100 + i, options={"start": tuple(starts[i])})
        np.testing.assert_array_equal(obs[i], o)
    pending = [False] * n
    seen = {"handovers": 0, "goal": 0, "collision": 0, "truncated": 0}
    for _ in range(steps):
        actions = _goal_policy(obs, rng, layout)
        obs, reward, terminated, truncated, info = envs.step(actions)
        for i, env in enumerate(singles):
            if pending[i]:
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, inf = env.step(int(actions[i]))
                seen["handovers"] += inf["handovers"]
                seen["goal"] += te and inf["is_success"]
                seen["collision"] += te and inf["collided"]
                seen["truncated"] += tr
            pending[i] = te or tr
            np.testing.assert_array_equal(obs[i], o)
            assert (reward[i], terminated[i], truncated[i]) == (r, te, tr)
            for key, value in inf.items():
                assert info["_" + key][i], key
                np.testing.assert_array_equal(info[key][i], np.asarray(value), err_msg=key)
            for key in STEP_ONLY_KEYS:
                assert info["_" + key][i] == (key in inf)
    assert all(v > 0 for v in seen.values()), seen


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["sync", "async", "vector_entry_point"])
def test_make_vec_runs_1000_steps_through_episode_ends(mode):
    envs = gym.make_vec(KINEMATIC, num_envs=4, vectorization_mode=mode, scenario="thesis")
    obs, _ = envs.reset(seed=3)
    rng = np.random.default_rng(3)
    ends = 0
    for _ in range(1000):
        obs, reward, terminated, truncated, info = envs.step(rng.integers(8, size=4))
        assert obs.shape == (4, 2) and reward.shape == (4,)
        assert info["path_serving_rsrp_dbm"].shape == (4, 75)
        ends += int((terminated | truncated).sum())
    envs.close()
    assert ends >= 4  # random headings hit the racks: several episodes ended and reset


def test_reset_mask_and_seed_list():
    envs = CampNavVectorEnv(3, "open_hall")
    obs, _ = envs.reset(seed=[5, 6, 7])
    single = gym.make(KINEMATIC, scenario="open_hall")
    np.testing.assert_array_equal(obs[1], single.reset(seed=6)[0])
    envs.step(np.array([0, 0, 0]))
    moved, _, _, _, _ = envs.step(np.array([0, 0, 0]))
    again, _ = envs.reset(seed=[None, 16, None], options={"reset_mask": np.array([False, True,
                                                                                   False])})
    np.testing.assert_array_equal(again[[0, 2]], moved[[0, 2]])
    np.testing.assert_array_equal(again[1], single.reset(seed=16)[0])


@pytest.mark.parametrize("kwargs, match", [
    ({"num_envs": 0}, "num_envs"), ({"render_mode": "rgb_array"}, "render"),
    ({"max_episode_steps": 0}, "max_episode_steps"), ({"step_length": -1.0}, "step_length"),
])
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CampNavVectorEnv(**{"scenario": "open_hall", **kwargs})


def test_bad_actions_and_options_raise():
    envs = CampNavVectorEnv(2, "open_hall")
    with pytest.raises(RuntimeError, match="reset"):
        envs.step(np.array([0, 0]))
    envs.reset(seed=0)
    for bad in (np.array([0]), np.array([0, 8]), np.array([0.0, 1.0]), [[0, 1]]):
        with pytest.raises(ValueError, match="actions must be"):
            envs.step(bad)
    with pytest.raises(ValueError, match="unknown reset options"):
        envs.reset(options={"begin": 1})
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": [True]})


def _single_env_draw(layout, rng):
    """What CampNavEnv.reset draws: sample_free, then the yaw, wrapped."""
    from camp_mujoco.robot.tracker import wrap_angle
    x, y = layout.sample_free(rng, 1)[0]
    return (float(x), float(y), wrap_angle(float(rng.uniform(-math.pi, math.pi))))


@pytest.mark.parametrize("blocked", [False, True])
def test_sample_start_poses_equals_sample_free_per_robot(blocked):
    """Bit for bit and the generators' states after; ``blocked``: an obstacle covers most
    of the start region, so that many robots need further tries."""
    from dataclasses import replace

    from camp_mujoco.envs.camp_nav_vector import sample_start_poses
    from camp_mujoco.scenario import load_scenario
    from camp_mujoco.world.layout import Box
    layout = load_scenario("thesis").layout
    if blocked:
        r = layout.start_region
        wall = Box(r.xmin - 1.0, r.ymin - 1.0, r.xmax + 1.0, r.ymin + 0.85 * (r.ymax - r.ymin))
        layout = replace(layout, obstacles=layout.obstacles + (wall,))
    seeds = list(range(60))
    ours = [np.random.default_rng(s) for s in seeds]
    theirs = [np.random.default_rng(s) for s in seeds]
    for _ in range(3):
        got = sample_start_poses(layout, ours)
        want = np.array([_single_env_draw(layout, rng) for rng in theirs])
        np.testing.assert_array_equal(got, want)
        for a, b in zip(ours, theirs):
            assert a.random() == b.random()  # the same generator state
    assert sample_start_poses(layout, []).shape == (0, 3)
    if blocked:  # the further tries ran: few first tries had a free candidate
        first = np.stack([np.random.default_rng(s).uniform(
            [layout.start_region.xmin, layout.start_region.ymin],
            [layout.start_region.xmax, layout.start_region.ymax], size=(16, 2))
            for s in seeds])
        assert layout.in_collision(first.reshape(-1, 2)).reshape(60, 16).all(axis=1).sum() > 5


@pytest.mark.parametrize("n", [1, 32])
def test_many_robots_random_policy_equal_single_envs(n):
    """32 robots, random headings from random starts: several robots reset in the same
    step, loud and quiet paths in one batch; a subset of robots checked against singles.
    One robot: the model's one-robot branch under the vector env's bookkeeping."""
    steps, check = 120, range(0, n, 3)
    envs = CampNavVectorEnv(n, "thesis", max_episode_steps=40)
    singles = {i: gym.make(KINEMATIC, scenario="thesis", max_episode_steps=40) for i in check}
    obs, info = envs.reset(seed=500)
    for i, env in singles.items():
        o, inf = env.reset(seed=500 + i)
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(9)
    pending = dict.fromkeys(check, False)
    multi_reset = handovers = 0
    for _ in range(steps):
        actions = rng.integers(8, size=n)
        obs, reward, terminated, truncated, info = envs.step(actions)
        multi_reset += int((~info["_reward_delay"]).sum() >= 2)
        handovers += int(info["handovers"].sum())
        for i, env in singles.items():
            if pending[i]:
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, inf = env.step(int(actions[i]))
            pending[i] = te or tr
            np.testing.assert_array_equal(obs[i], o)
            assert (reward[i], terminated[i], truncated[i]) == (r, te, tr)
            for key, value in inf.items():
                np.testing.assert_array_equal(info[key][i], np.asarray(value), err_msg=key)
    assert n == 1 or (multi_reset > 3 and handovers > 3), (multi_reset, handovers)
