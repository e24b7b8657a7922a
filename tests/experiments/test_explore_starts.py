"""Exploring starts (training.explore_starts): the archive, and the training loop with it."""

import numpy as np
import pytest

from camp_mujoco.agents import CheckpointError, HybridQAgent
from camp_mujoco.agents.checkpoint import json_array, load_npz, save_npz
from camp_mujoco.experiments.config import ConfigError, load_config
from camp_mujoco.experiments.explore_starts import StartArchive
from camp_mujoco.experiments.training import (CHECKPOINT, FINAL_AGENT, exploring_start,
                                              load_checkpoint, make_env, train)

TINY = ["training.episodes=8", "training.eval_every=4", "training.eval_starts=2",
        "training.checkpoint_every=2", "quantizer.params.bins=[4, 4]"]


def test_the_archive_counts_cells_keeps_first_positions_and_favours_rare_cells():
    archive = StartArchive(1.0)
    for _ in range(99):
        archive.add(0.5, 0.5)
    archive.add(0.2, 0.9)          # the same cell: counted, its position not replaced
    archive.add(3.7, 1.2)
    assert len(archive) == 2
    np.testing.assert_allclose(archive.weights(), np.array([1 / np.sqrt(101), 1 / np.sqrt(2)])
                               / (1 / np.sqrt(101) + 1 / np.sqrt(2)))
    draws = [archive.sample(np.random.default_rng(s)) for s in range(400)]
    rare = sum(d[:2] == (3.7, 1.2) for d in draws)
    assert 0.8 * 400 < rare < 0.95 * 400       # p = 0.877 for the rarely visited cell
    assert all(d[:2] in ((0.5, 0.5), (3.7, 1.2)) and -np.pi <= d[2] < np.pi for d in draws)
    assert archive.sample(np.random.default_rng(7)) == archive.sample(np.random.default_rng(7))
    with pytest.raises(ValueError, match="empty"):
        StartArchive(1.0).sample(np.random.default_rng(0))


def test_the_archive_round_trips_and_rejects_malformed_json():
    archive = StartArchive(0.5)
    for x, y in ((0.1, 0.2), (1.3, 0.2), (1.4, 0.3), (-0.2, 2.0)):
        archive.add(x, y)
    back = StartArchive.from_json(archive.to_json())
    assert back.to_json() == archive.to_json()
    np.testing.assert_array_equal(back.weights(), archive.weights())
    for bad in ({"cell_m": 0.5}, {"cell_m": -1.0, "cells": []},
                {"cell_m": 0.5, "cells": [[0, 0, 0, 0.1, 0.1]]},
                {"cell_m": 0.5, "cells": [[0, 0, 1, 0.9, 0.1]]},
                {"cell_m": 0.5, "cells": [[0, 0, 1, 0.1, 0.1], [0, 0, 2, 0.2, 0.2]]},
                {"cell_m": 0.5, "cells": [[0, 0, 1, float("nan"), 0.1]]}):
        with pytest.raises(ValueError):
            StartArchive.from_json(bad)
    with pytest.raises(ValueError, match="cell_m"):
        StartArchive(0.0)


def test_zero_probability_never_draws_and_one_always_does():
    config = load_config("grid", TINY)
    archive = StartArchive(1.0)
    assert exploring_start(config.training, archive, 5) is None   # empty: the start region
    archive.add(2.0, 3.0)
    off = load_config("grid", TINY + ["training.explore_starts=0.0"]).training
    on = load_config("grid", TINY + ["training.explore_starts=1.0"]).training
    assert all(exploring_start(off, archive, s) is None for s in range(20))
    assert all(exploring_start(on, archive, s)[:2] == (2.0, 3.0) for s in range(20))
    assert exploring_start(on, archive, 3) == exploring_start(on, archive, 3)


def test_training_with_exploring_starts_resumes_exactly_and_leaves_evaluation_alone(tmp_path):
    config = load_config("grid", TINY + ["training.explore_starts=0.7"])
    plain = train(load_config("grid", TINY), tmp_path / "plain", progress=False)
    full = train(config, tmp_path / "full", progress=False)
    part = tmp_path / "part"
    train(config, part, progress=False, stop_after=5)
    agent, state = load_checkpoint(part / CHECKPOINT)
    archive = StartArchive.from_json(state["start_archive"])
    assert len(archive) > 1 and agent.episodes == 5   # stop_after leaves a checkpoint
    train(config, part, progress=False)
    a, b = (HybridQAgent.load(p / FINAL_AGENT) for p in (tmp_path / "full", part))
    np.testing.assert_array_equal(a.q_table, b.q_table)
    np.testing.assert_array_equal(a.visit_counts, b.visit_counts)
    _, final_state = load_checkpoint(tmp_path / "full" / FINAL_AGENT)
    _, resumed_state = load_checkpoint(part / FINAL_AGENT)
    assert final_state["start_archive"] == resumed_state["start_archive"]
    # the same evaluation starts as without exploring starts; training differs
    assert [r["start"] for r in full["per_start"]] == [r["start"] for r in plain["per_start"]]
    plain_agent = HybridQAgent.load(tmp_path / "plain" / FINAL_AGENT)
    assert not np.array_equal(plain_agent.visit_counts, a.visit_counts)
    # some training episode started outside the scenario's start region
    env = make_env(config)
    region = env.unwrapped.layout.start_region
    cells = np.array([c[3:] for c in final_state["start_archive"]["cells"]])
    assert not region.contains(cells).all()


def test_a_corrupt_archive_in_a_checkpoint_is_a_checkpoint_error(tmp_path):
    config = load_config("grid", TINY + ["training.explore_starts=0.5"])
    train(config, tmp_path, progress=False, stop_after=2)
    arrays = load_npz(tmp_path / CHECKPOINT)
    _, state = load_checkpoint(tmp_path / CHECKPOINT)
    state["start_archive"]["cells"][0][2] = -3
    arrays["training_state"] = json_array(state)
    save_npz(tmp_path / CHECKPOINT, arrays)
    with pytest.raises(CheckpointError, match="start_archive"):
        train(config, tmp_path, progress=False)


@pytest.mark.parametrize("override, field", [("training.explore_starts=1.5", "explore_starts"),
                                             ("training.explore_starts=-0.1", "explore_starts"),
                                             ("training.explore_cell_m=0.0", "explore_cell_m"),
                                             ('training.explore_starts="often"', "explore_starts")])
def test_bad_settings_name_the_field(override, field):
    with pytest.raises(ConfigError, match=f"training.{field}"):
        load_config("grid", TINY + [override])


def test_batched_training_refuses_exploring_starts():
    from camp_mujoco.experiments.batched_training import check_batched_config
    with pytest.raises(ConfigError, match="training.explore_starts"):
        check_batched_config(load_config("grid", TINY + ["training.explore_starts=0.5"]))


def test_the_benchmark_has_an_exploring_start_track():
    from camp_mujoco.experiments.benchmark import METHODS, build_specs
    from camp_mujoco.experiments.sweep import SweepError
    assert {"explore_voda_K121", "explore_grid_K121"} <= set(METHODS)
    specs = build_specs(["open_hall"], ["explore_voda_K121", "explore_grid_K121", "voda_K121"],
                        2, 10, 3, False)
    by_label = {s.label: s for s in specs}
    assert "training.explore_starts=0.5" in by_label["explore_voda_K121"].overrides
    assert "training.explore_until=5" in by_label["explore_voda_K121"].overrides
    assert "quantizer.params.K_max=121" in by_label["explore_voda_K121"].overrides
    assert "quantizer.params.bins=[11, 11]" in by_label["explore_grid_K121"].overrides
    assert not any("explore" in o for o in by_label["voda_K121"].overrides)
    assert by_label["explore_voda_K121"].key != by_label["voda_K121"].key
    with pytest.raises(SweepError, match="exploring starts"):
        build_specs(["open_hall"], ["explore_voda_K121"], 2, 10, 3, False, n_envs=4)


def test_explore_learners_are_compared_with_the_grid_of_their_track():
    from camp_mujoco.experiments.benchmark import oda_vs_equal_k_grid
    from comparison_inputs import rows_and_records
    rows, records = rows_and_records((("explore_voda_K121", 118.0, [100.0, 102.0, 104.0]),
                                      ("explore_grid_K121", 121.0, [90.0, 91.0, 92.0]),
                                      ("grid_K121", 121.0, [50.0, 51.0, 52.0])))
    row, blind = oda_vs_equal_k_grid(records, rows)
    assert row["learner"] == "explore_voda_K121" and row["grid"] == "explore_grid_K121"
    assert row["basis"] == "same K_max" and row["difference"] == pytest.approx(102.0 - 91.0)
    # and against the blind track's grid, which has neither mechanism
    assert blind["grid"] == "grid_K121" and blind["basis"] == "same K_max, blind grid"
    assert blind["difference"] == pytest.approx(102.0 - 51.0)


def test_a_refused_start_is_forgotten_and_the_episode_starts_in_the_start_region():
    from camp_mujoco.experiments.training import train_episode
    config = load_config("grid", TINY)
    env = make_env(config)
    layout = env.unwrapped.layout
    wall = layout.obstacles[0]
    inside = (0.5 * (wall.xmin + wall.xmax), 0.5 * (wall.ymin + wall.ymax))
    archive = StartArchive(1.0)
    archive.add(*inside)
    agent = config.make_agent(env.observation_space, env.action_space)
    _, decisions = train_episode(agent, env, 3, start=(*inside, 0.0), archive=archive)
    assert decisions >= 1 and archive.to_json()["cells"][0][3:] == [None, None]
    first = env.unwrapped._episode["start"]
    assert layout.start_region.contains(np.array(first[:2]))
    assert len(archive) > 1                            # the episode's own positions
    assert all(archive.sample(np.random.default_rng(s))[:2] != inside for s in range(50))
    lone = StartArchive(1.0)
    lone.add(2.5, 2.5)
    lone.forget(2.2, 2.9)
    with pytest.raises(ValueError, match="empty"):
        lone.sample(np.random.default_rng(0))          # its only cell has no position now
    lone.add(2.6, 2.4)                                 # its next visit gives it one again
    assert lone.sample(np.random.default_rng(0))[:2] == (2.6, 2.4)
    assert lone.to_json()["cells"] == [[2, 2, 2, 2.6, 2.4]]
    back = StartArchive.from_json({"cell_m": 1.0, "cells": [[0, 0, 4, None, None]]})
    assert len(back) == 1 and back.to_json()["cells"] == [[0, 0, 4, None, None]]


def test_exploring_starts_stop_at_explore_until():
    archive = StartArchive(1.0)
    archive.add(2.0, 3.0)
    tr = load_config("grid", TINY + ["training.explore_starts=1.0",
                                     "training.explore_until=5"]).training
    assert all(exploring_start(tr, archive, s, e) is not None for s in range(5) for e in range(5))
    assert all(exploring_start(tr, archive, s, e) is None for s in range(5) for e in (5, 6, 100))
    with pytest.raises(ConfigError, match="training.explore_until"):
        load_config("grid", TINY + ["training.explore_until=-1"])


def test_an_archive_of_forgotten_positions_gives_the_start_region():
    archive = StartArchive(1.0)
    archive.add(2.5, 2.5)
    archive.forget(2.5, 2.5)
    assert len(archive) == 1 and archive.n_positions == 0
    on = load_config("grid", TINY + ["training.explore_starts=1.0"]).training
    assert all(exploring_start(on, archive, s) is None for s in range(10))
