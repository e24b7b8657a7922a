"""A two-run sweep on a local Ray instance gives the same records as the process pool.

Ray is installed by the ``test`` extra (``pip install -e ".[test]"``); the sweep starts the
local instance itself (``ray.init(num_cpus=workers, include_dashboard=False)``, its own
init path) and shuts it down again.
"""

import json

import pytest

from camp_mujoco.experiments.sweep import RunSpec, run_sweep

TINY = ("training.episodes=3", "training.eval_every=3", "training.eval_starts=2",
        "training.checkpoint_every=3")
#: The only machine-dependent field of a result record.
MACHINE_DEPENDENT = {"wall_s"}


def _strip(record):
    return {k: v for k, v in record.items() if k not in MACHINE_DEPENDENT}


@pytest.mark.slow  # 9-15 s quiet, more under load: Ray start-up and shut-down dominate
def test_ray_sweep_equals_process_pool(tmp_path, monkeypatch):
    import ray  # the test extra installs it: pip install -e ".[test]"

    monkeypatch.delenv("RAY_ADDRESS", raising=False)  # a local instance, not a cluster
    specs = [RunSpec("grid", "thesis", seed=s, overrides=TINY, label="grid") for s in (0, 1)]
    assert not ray.is_initialized()
    on_ray = run_sweep(specs, tmp_path / "ray", backend="ray", workers=2, progress=False)
    assert not ray.is_initialized()  # the sweep shut down the instance it started
    pooled = run_sweep(specs, tmp_path / "pool", backend="process", workers=2, progress=False)
    assert on_ray["computed"] == pooled["computed"] == [s.key for s in specs]

    assert [_strip(r) for r in on_ray["results"]] == [_strip(r) for r in pooled["results"]]
    for spec in specs:  # the stored files agree too, and the records are complete
        a = json.loads((tmp_path / "ray" / "runs" / f"{spec.key}.json").read_text())
        b = json.loads((tmp_path / "pool" / "runs" / f"{spec.key}.json").read_text())
        assert _strip(a) == _strip(b)
        assert set(a) - MACHINE_DEPENDENT == {"key", "method", "scenario", "seed", "overrides",
                                              "label", "n_envs", "summary", "per_start", "K",
                                              "episodes"}
        assert len(a["per_start"]) == 2 and a["episodes"] == 3
