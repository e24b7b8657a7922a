"""CampNav-v0 returns the same numbers as the recorded reference (``camp_nav_reference.npz``,
recorded before the radio path was optimised; see ``camp_nav_reference.py``)."""

import numpy as np
import pytest

from camp_nav_reference import FIXTURE, PATH_KEYS, SCALAR_KEYS, record, trajectories

TOL = 1e-12  # absolute, on every float the env returns


@pytest.fixture(scope="module")
def reference():
    with np.load(FIXTURE) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("scenario, name, seed", list(trajectories()))
def test_trajectory_matches_reference(reference, scenario, name, seed):
    got = record(scenario, name, seed)
    want = {k.split("/", 2)[2]: v for k, v in reference.items()
            if k.startswith(f"{scenario}/{name}/")}
    assert sorted(got) == sorted(want)
    # event structure first: same resets, same episode ends, same info keys and types
    for key in ("is_step", "step_types", "terminated", "truncated", "info_keys", "info_types",
                "serving_cell_name", *(k + "_len" for k in PATH_KEYS)):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    assert got["obs"].dtype == want["obs"].dtype
    for key in ("obs", "reward", "rsrp_dbm", "pose", *SCALAR_KEYS, *PATH_KEYS):
        np.testing.assert_allclose(got[key], want[key], rtol=0, atol=TOL, equal_nan=True,
                                   err_msg=key)
