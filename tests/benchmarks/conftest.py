"""Fixtures of the benchmark-script tests: a script of ``benchmarks/`` loaded as a module."""

import importlib.util
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.fixture(scope="session")
def load_benchmark():
    """``load_benchmark(name)``: ``benchmarks/<name>.py`` imported as a module (once)."""
    loaded = {}

    def load(name: str):
        if name not in loaded:
            spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            loaded[name] = module
        return loaded[name]

    return load


@pytest.fixture(scope="session")
def train_tiny(tmp_path_factory):
    """``train_tiny(config, episodes, eval_starts, overrides)``: the directory of a finished
    ``camp train`` run of the shipped config ``config`` for ``episodes`` episodes with
    ``eval_starts`` final evaluation starts, no learning curve and no intermediate
    checkpoint, plus ``overrides`` (for scripts that read stored runs)."""
    from camp_mujoco.experiments.config import load_config
    from camp_mujoco.experiments.training import train

    def run(config: str, episodes: int, eval_starts: int, overrides: list[str] = ()) -> Path:
        out = tmp_path_factory.mktemp(config) / "run"
        quiet = [f"training.episodes={episodes}", "training.eval_every=0",
                 f"training.eval_starts={eval_starts}", "training.checkpoint_every=0"]
        train(load_config(config, quiet + list(overrides)), out, progress=False)
        return out

    return run


@pytest.fixture
def tampered_copy(tmp_path):
    """``tampered_copy(run)``: a copy of a stored run whose recorded final mean return is
    off by 1 (a run the scripts must refuse as not reproducing)."""
    import json
    import shutil

    def copy(run: Path) -> Path:
        target = tmp_path / "tampered"
        shutil.copytree(run, target)
        final = json.loads((target / "final_eval.json").read_text())
        final["summary"]["mean_full_return"] += 1.0
        (target / "final_eval.json").write_text(json.dumps(final))
        return target

    return copy
