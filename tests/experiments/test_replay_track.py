"""The benchmark's replay_ track: replayed Q updates and a greedy policy on averaged Q."""

import pytest

from comparison_inputs import rows_and_records
from camp_mujoco.experiments.benchmark import (METHODS, REPLAY_OVERRIDES, build_specs,
                                              oda_vs_equal_k_grid)
from camp_mujoco.experiments.config import load_config
from camp_mujoco.experiments.sweep import SweepError


def test_the_track_adds_replay_and_averaging_to_the_grid_and_voda_runs():
    assert {"replay_voda_K121", "replay_grid_K121", "replay_voda_K49", "replay_grid_K49"} <= set(METHODS)
    specs = build_specs(["open_hall"], ["replay_voda_K121", "replay_grid_K121", "voda_K121"],
                        2, 10, 3, False)
    by_label = {s.label: s for s in specs}
    for label in ("replay_voda_K121", "replay_grid_K121"):
        assert set(REPLAY_OVERRIDES) <= set(by_label[label].overrides)
    assert "quantizer.params.K_max=121" in by_label["replay_voda_K121"].overrides
    assert "quantizer.params.bins=[11, 11]" in by_label["replay_grid_K121"].overrides
    assert by_label["replay_grid_K121"].method == "grid"
    assert not any("replay_batch" in o or "q_average" in o for o in by_label["voda_K121"].overrides)
    assert by_label["replay_voda_K121"].key != by_label["voda_K121"].key
    # the overrides are real config fields of both learners
    for label in ("replay_voda_K121", "replay_grid_K121"):
        spec = by_label[label]
        agent = load_config(spec.method, list(spec.overrides)).agent
        assert agent["replay_batch"] == 4 and agent["q_average"] == 100
        assert agent["replay_capacity"] == 50000


def test_the_batched_path_refuses_the_track():
    with pytest.raises(SweepError, match="replayed Q updates"):
        build_specs(["open_hall"], ["replay_voda_K121"], 2, 10, 3, False, n_envs=4)


def test_replay_learners_are_compared_with_both_grids_when_both_ran():
    rows, records = rows_and_records((("replay_voda_K121", 118.0, [100.0, 102.0, 104.0]),
                                      ("replay_grid_K121", 121.0, [90.0, 91.0, 92.0]),
                                      ("grid_K121", 121.0, [95.0, 96.0, 97.0])))
    same, blind = oda_vs_equal_k_grid(records, rows)
    assert (same["grid"], same["basis"]) == ("replay_grid_K121", "same K_max")
    assert same["difference"] == pytest.approx(11.0)
    assert (blind["grid"], blind["basis"]) == ("grid_K121", "same K_max, blind grid")
    assert blind["difference"] == pytest.approx(6.0)
    # without the track's own grid, the blind comparison alone
    (only,) = oda_vs_equal_k_grid([r for r in records if r["method"] != "replay_grid_K121"],
                                  [r for r in rows if r["method"] != "replay_grid_K121"])
    assert only["grid"] == "grid_K121"
