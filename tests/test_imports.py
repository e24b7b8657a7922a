"""What importing the package costs and what it registers, each in a fresh interpreter
(a subprocess: this test process has long imported gymnasium and mujoco)."""

import subprocess
import sys

import pytest


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)


def test_radio_and_agents_import_neither_gymnasium_nor_mujoco():
    run = _python("import sys, camp_mujoco.radio, camp_mujoco.agents; "
                  "assert 'gymnasium' not in sys.modules and 'mujoco' not in sys.modules, "
                  "sorted(m for m in ('gymnasium', 'mujoco') if m in sys.modules)")
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize("order", [
    "camp_mujoco, gymnasium", "gymnasium, camp_mujoco",
    # gymnasium's first import from inside our own modules (the hook fires mid-import)
    "camp_mujoco.envs", "camp_mujoco.envs.camp_nav", "camp_mujoco.experiments.config",
    "camp_mujoco.sim.mujoco_backend"])
def test_import_camp_mujoco_registers_the_envs_in_either_order(order):
    run = _python(
        f"import sys, {order}\n"
        "import gymnasium as gym\n"
        "env = gym.make('camp_mujoco/CampNav-v0')\n"
        "assert env.unwrapped.backend_name == 'kinematic'\n"
        "envs = gym.make_vec('camp_mujoco/CampNav-v0', num_envs=2, "
        "vectorization_mode='vector_entry_point')\n"
        "assert type(envs).__name__ == 'CampNavVectorEnv'\n"
        "assert gym.spec('camp_mujoco/CampNavMujoco-v0').max_episode_steps == 1000\n"
        "import camp_mujoco\n"
        "assert set(camp_mujoco.ENV_IDS) <= set(gym.registry)\n"
        "# the loader of gymnasium is its own again (not the registering hook)\n"
        "assert type(sys.modules['gymnasium'].__spec__.loader).__name__ == 'SourceFileLoader'\n")
    assert run.returncode == 0, run.stderr


def test_importing_the_package_sets_the_egl_backend_unless_chosen():
    code = "import os, camp_mujoco; print(os.environ['MUJOCO_GL'])"
    env = {k: v for k, v in __import__("os").environ.items() if k != "MUJOCO_GL"}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120)
    assert run.returncode == 0 and run.stdout.strip() == "egl", run.stderr
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**env, "MUJOCO_GL": "osmesa"}, timeout=120)
    assert run.returncode == 0 and run.stdout.strip() == "osmesa", run.stderr


ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def test_import_linter_contracts_hold():
    """``lint-imports`` with the contracts of pyproject.toml (the layer order of
    ARCHITECTURE.md, the agents' and the radio model's forbidden imports)."""
    pytest.importorskip("importlinter")  # in the test extra
    run = subprocess.run(
        [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports; "
         "sys.exit(lint_imports(config_filename='pyproject.toml', no_cache=True, "
         "no_logo=True))"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 broken" in run.stdout


def test_no_import_cycle_between_subpackages():
    """Squashed to its subpackages (and top-level modules), the import graph of camp_mujoco
    is acyclic: every chain of imports between two of them runs one way only."""
    grimp = pytest.importorskip("grimp")  # installed with import-linter
    graph = grimp.build_graph("camp_mujoco")
    top = {m.split(".")[1] for m in graph.modules if m.count(".") == 1}
    edges = {p: set() for p in top}
    for module in graph.modules:
        if module == "camp_mujoco":
            continue
        a = module.split(".")[1]
        for imported in graph.find_modules_directly_imported_by(module):
            if imported != "camp_mujoco" and imported.split(".")[1] != a:
                edges[a].add(imported.split(".")[1])
        assert "camp_mujoco" not in graph.find_modules_directly_imported_by(module), (
            f"{module} imports the root package (its __init__ registers the envs)")
    state: dict[str, int] = {}

    def visit(node, path):
        state[node] = 1
        for nxt in sorted(edges[node]):
            assert state.get(nxt) != 1, "import cycle: " + " -> ".join(path + [node, nxt])
            if nxt not in state:
                visit(nxt, path + [node])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
