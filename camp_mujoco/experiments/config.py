"""Run configurations: a TOML file with strict keys, dotted command-line overrides.

A run configuration has four sections (every key optional; missing keys take the defaults
below; an unknown key anywhere is an error naming the file, the field and the value)::

    [env]                       # which environment, and how it rewards
    id = "camp_mujoco/CampNav-v0"   # or "camp_mujoco/CampNavMujoco-v0"
    scenario = "thesis"             # shipped scenario name or TOML path
    reward_weights = [1.0, 1.0, 1.0]  # [delay, signal, handover] of eq. 4.2
    step_length = 1.0               # target distance of one decision [m]
    [env.kwargs]                    # any other keyword argument of CampNavEnv
    observe_radio = false

    [quantizer]                 # passed to make_quantizer(name, **params)
    name = "oda"
    [quantizer.params]              # ``dim`` defaults to the observation dimension
    K_max = 128

    [agent]                     # HybridQAgent keyword arguments (its seed is training.seed)
    alpha = 0.5

    [training]
    episodes = 600              # training episodes
    seed = 0                    # agent seed; episode e resets the env with seed (seed, e)
    eval_every = 50             # greedy evaluation every n episodes (0: only at the end)
    eval_starts = 20            # number of fixed evaluation starts
    eval_seed = 12345           # seed of the evaluation starts (same for every method)
    checkpoint_every = 50       # checkpoint every n episodes (0: only at the end)
    explore_starts = 0.0        # probability of an exploring start (experiments.explore_starts)
    explore_cell_m = 1.0        # cell side of the exploring-start archive [m]
    explore_until = 0           # exploring starts only in episodes < n (0: in every episode)
    select_starts = 0           # validation starts of policy selection (0: the last agent)
    select_every = 50           # validate the greedy policy every n episodes
    select_seed = 4321          # seed of the validation starts (must differ from eval_seed)

``load_config(name_or_path, overrides)`` reads a shipped config by name (``oda``, ``grid``,
``svq``, ``som``; see ``camp_mujoco/configs/``) or a TOML path, applies overrides such as
``"training.episodes=50"`` or ``"quantizer.params.bins=[6, 6]"`` (the value is read as a
TOML value, else as a bare string), and validates the result: the quantizer and the agent
are built once with the resolved parameters so that any bad value fails here, before
training starts. ``RunConfig.to_dict()`` is the fully resolved configuration (JSON-able).
"""

from __future__ import annotations

import copy
import inspect
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "ConfigError", "EnvConfig", "QuantizerConfig", "TrainingConfig", "RunConfig",
    "load_config", "config_from_dict", "apply_override", "list_configs", "config_digest",
    "SECTIONS",
]


class ConfigError(ValueError):
    """A run configuration is malformed; names the source (file or --set), field and value."""

    def __init__(self, source: str, field_name: str, value: Any, problem: str):
        self.source, self.field, self.value, self.problem = str(source), field_name, value, problem
        super().__init__(f"{source}: {field_name} = {value!r}: {problem}")


ENV_DEFAULTS: dict[str, Any] = {
    "id": "camp_mujoco/CampNav-v0",
    "scenario": "thesis",
    "reward_weights": [1.0, 1.0, 1.0],
    "step_length": 1.0,
    "kwargs": {},
}
QUANTIZER_DEFAULTS: dict[str, Any] = {"name": "oda", "params": {}}
TRAINING_DEFAULTS: dict[str, Any] = {
    "episodes": 600,
    "seed": 0,
    "eval_every": 50,
    "eval_starts": 20,
    "eval_seed": 12345,
    "checkpoint_every": 50,
    "explore_starts": 0.0,
    "explore_cell_m": 1.0,
    "explore_until": 0,
    "select_starts": 0,
    "select_every": 50,
    "select_seed": 4321,
}
SECTIONS = ("env", "quantizer", "agent", "training")
#: CampNavEnv arguments set by their own [env] keys or by the runner, not by [env.kwargs].
_ENV_RESERVED = {"scenario", "step_length", "reward_weights", "render_mode"}
#: HybridQAgent arguments that the runner supplies.
_AGENT_RESERVED = {"self", "observation_space", "action_space", "quantizer", "seed"}


@dataclass(frozen=True)
class EnvConfig:
    """[env]: a registered CampNav id, its scenario, reward weights and other arguments."""

    id: str
    scenario: str
    reward_weights: tuple[float, float, float]
    step_length: float
    kwargs: dict = field(default_factory=dict)

    def make_kwargs(self) -> dict:
        """Keyword arguments for ``gymnasium.make(self.id, **...)``."""
        return dict(self.kwargs, scenario=self.scenario, step_length=self.step_length,
                    reward_weights=tuple(self.reward_weights))


@dataclass(frozen=True)
class QuantizerConfig:
    """[quantizer]: ``make_quantizer(name, **params)`` (``dim`` resolved)."""

    name: str
    params: dict


@dataclass(frozen=True)
class TrainingConfig:
    """[training]: budget, seeds, evaluation and checkpoint cadence (see module docstring)."""

    episodes: int
    seed: int
    eval_every: int
    eval_starts: int
    eval_seed: int
    checkpoint_every: int
    explore_starts: float = 0.0
    explore_cell_m: float = 1.0
    explore_until: int = 0
    select_starts: int = 0
    select_every: int = 50
    select_seed: int = 4321


@dataclass(frozen=True)
class RunConfig:
    """A validated run configuration; ``source`` names where it was read from."""

    env: EnvConfig
    quantizer: QuantizerConfig
    agent: dict
    training: TrainingConfig
    source: str = "<dict>"
    overrides: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """The fully resolved configuration (every section, defaults filled in)."""
        return {
            "env": {"id": self.env.id, "scenario": self.env.scenario,
                    "reward_weights": list(self.env.reward_weights),
                    "step_length": self.env.step_length, "kwargs": copy.deepcopy(self.env.kwargs)},
            "quantizer": {"name": self.quantizer.name, "params": copy.deepcopy(self.quantizer.params)},
            "agent": copy.deepcopy(self.agent),
            "training": {k: getattr(self.training, k) for k in TRAINING_DEFAULTS},
        }

    def run_name(self) -> str:
        """``<env>__<scenario>__<quantizer>__seed<seed>`` (CleanRL-style run name), a single
        safe path component: a scenario given as a path contributes its file stem."""
        env = self.env.id.split("/")[-1]
        return (f"{env}__{_path_label(self.env.scenario)}__{_path_label(self.quantizer.name)}"
                f"__seed{self.training.seed}")

    def make_agent(self, observation_space, action_space):
        """A fresh HybridQAgent (and its quantizer) for this configuration."""
        from camp_mujoco.agents import HybridQAgent, make_quantizer

        quantizer = make_quantizer(self.quantizer.name, **self.quantizer.params)
        return HybridQAgent(observation_space, action_space, quantizer,
                            seed=self.training.seed, **self.agent)


def _path_label(text: str) -> str:
    from camp_mujoco.scenario import scenario_label

    return scenario_label(text)


# ---------------------------------------------------------------------------- loading
def config_dir():
    """The shipped default configurations (``camp_mujoco/configs``)."""
    return resources.files("camp_mujoco") / "configs"


def list_configs() -> list[str]:
    """Names of the shipped configurations."""
    return sorted(p.name[:-5] for p in config_dir().iterdir() if p.name.endswith(".toml"))


def _read_toml(name_or_path: str | Path) -> tuple[dict, str]:
    text = str(name_or_path)
    path = Path(text)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ConfigError(text, "<file>", text, "no such config file")
        source, data = str(path), path.read_bytes()
    else:
        res = config_dir() / f"{text}.toml"
        if not res.is_file():
            raise ConfigError(text, "<config>", text,
                              f"no shipped config of that name; choose one of {list_configs()} "
                              "or give a path to a .toml file")
        source, data = f"camp_mujoco/configs/{text}.toml", res.read_bytes()
    try:
        return tomllib.loads(data.decode("utf-8")), source
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(source, "<file>", Path(source).name, f"not valid TOML ({exc})") from None


def config_digest(name_or_path: str | Path) -> str:
    """16 hex digits of SHA-256 of a config file's parsed content (comments and layout do
    not count): a sweep keys its runs with it, so editing a config means new runs, never a
    stale stored result. Raises ``ConfigError`` like `load_config`."""
    import hashlib
    import json

    raw, _ = _read_toml(name_or_path)
    text = json.dumps(raw, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word, e.g. env.scenario=open_hall


def apply_override(raw: dict, override: str) -> dict:
    """Return a copy of ``raw`` with one ``section.key[.sub]=value`` override applied."""
    source = f"--set {override}"
    if "=" not in override:
        raise ConfigError(source, "<override>", override, "expected KEY=VALUE, e.g. training.episodes=50")
    key, text = override.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if len(parts) < 2 or not all(parts):
        raise ConfigError(source, key, text, f"expected a dotted key SECTION.KEY with SECTION in {list(SECTIONS)}")
    if parts[0] not in SECTIONS:
        raise ConfigError(source, key, text, f"unknown section {parts[0]!r}; valid: {list(SECTIONS)}")
    out = copy.deepcopy(raw)
    node = out
    for i, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(source, ".".join(parts[: i + 1]), child, "is not a table; cannot set a sub-key")
        node = child
    node[parts[-1]] = _parse_value(text.strip())
    return out


def load_config(name_or_path: str | Path = "oda", overrides: list[str] | tuple[str, ...] = ()) -> RunConfig:
    """Read a shipped config (by name) or a TOML file, apply ``overrides``, validate."""
    raw, source = _read_toml(name_or_path)
    check_tables(raw, source)
    for ov in overrides:
        raw = apply_override(raw, ov)
    return config_from_dict(raw, source, overrides=tuple(overrides))


def check_tables(raw: dict, source: str) -> None:
    unknown = sorted(set(raw) - set(SECTIONS))
    if unknown:
        raise ConfigError(source, unknown[0], raw[unknown[0]], f"unknown section; valid: {list(SECTIONS)}")
    for name in SECTIONS:
        if name in raw and not isinstance(raw[name], dict):
            raise ConfigError(source, name, raw[name], "must be a table")


# ---------------------------------------------------------------------------- validation
def _src(source: str, overrides: tuple[str, ...], field_name: str) -> str:
    """Blame the last override that touched ``field_name``, else the file."""
    for ov in reversed(overrides):
        key = ov.split("=", 1)[0].strip()
        if key == field_name or field_name.startswith(key + ".") or key.startswith(field_name + "."):
            return f"{source} (--set {ov})"
    return source


def _int(src, name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(src, name, value, "must be an integer")
    if value < minimum:
        raise ConfigError(src, name, value, f"must be >= {minimum}")
    return value


def _number(src, name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(src, name, value, "must be a finite number")
    return float(value)


def _section(raw: dict, name: str, defaults: dict | None, source, overrides) -> dict:
    table = raw.get(name, {})
    if not isinstance(table, dict):
        raise ConfigError(_src(source, overrides, name), name, table, "must be a table")
    if defaults is None:
        return dict(table)
    for key in table:
        if key not in defaults:
            raise ConfigError(_src(source, overrides, f"{name}.{key}"), f"{name}.{key}", table[key],
                              f"unknown key; valid: {sorted(defaults)}")
    return {**copy.deepcopy(defaults), **table}


def _env_class(env_id: str):
    import gymnasium

    from camp_mujoco.envs import ENV_IDS

    if env_id not in ENV_IDS:
        return None
    entry = gymnasium.spec(env_id).entry_point
    if isinstance(entry, str):  # "module:Class": the class, so that its signature is read
        import importlib

        module, _, name = entry.partition(":")
        entry = getattr(importlib.import_module(module), name)
    # the registry's creator (`camp_nav.make_camp_nav`) takes the class's arguments
    return getattr(entry, "env_class", entry)


def _observation_dim(kwargs: dict) -> int:
    dim = 2
    if kwargs.get("observe_heading"):
        dim += 1
    if kwargs.get("observe_radio"):
        dim += 2
    if kwargs.get("observe_scan"):
        from camp_mujoco.world.lidar import LidarParams

        dim += LidarParams.from_value(kwargs.get("lidar")).beams
    return dim


def config_from_dict(raw: dict, source: str = "<dict>", overrides: tuple[str, ...] = ()) -> RunConfig:
    """Validate a raw (TOML-shaped) configuration; raises ConfigError naming the field."""
    from camp_mujoco.agents import AgentConfigError, HybridQAgent, make_quantizer
    from camp_mujoco.agents.quantizers import QUANTIZERS, quantizer_parameters
    from camp_mujoco.envs import ENV_IDS

    check_tables(raw, source)
    s = lambda f: _src(source, overrides, f)  # noqa: E731

    # [env]
    env = _section(raw, "env", ENV_DEFAULTS, source, overrides)
    if env["id"] not in ENV_IDS:
        raise ConfigError(s("env.id"), "env.id", env["id"], f"unknown environment; valid: {sorted(ENV_IDS)}")
    if not isinstance(env["scenario"], str) or not env["scenario"]:
        raise ConfigError(s("env.scenario"), "env.scenario", env["scenario"], "must be a scenario name or path")
    from camp_mujoco.scenario import ScenarioError, load_scenario

    try:
        load_scenario(env["scenario"])
    except (ScenarioError, FileNotFoundError, ValueError) as exc:
        raise ConfigError(s("env.scenario"), "env.scenario", env["scenario"], str(exc)) from None
    rw = env["reward_weights"]
    if not isinstance(rw, list) or len(rw) != 3:
        raise ConfigError(s("env.reward_weights"), "env.reward_weights", rw, "must be [delay, signal, handover]")
    rw = tuple(_number(s("env.reward_weights"), "env.reward_weights", w) for w in rw)
    step_length = _number(s("env.step_length"), "env.step_length", env["step_length"])
    if step_length <= 0:
        raise ConfigError(s("env.step_length"), "env.step_length", env["step_length"], "must be > 0 [m]")
    kwargs = env["kwargs"]
    if not isinstance(kwargs, dict):
        raise ConfigError(s("env.kwargs"), "env.kwargs", kwargs, "must be a table")
    valid_env = [p for p in inspect.signature(_env_class(env["id"]).__init__).parameters
                 if p not in _ENV_RESERVED and p != "self"]
    for key, value in kwargs.items():
        if key not in valid_env:
            hint = f" (set it as env.{key})" if key in _ENV_RESERVED - {"render_mode"} else ""
            raise ConfigError(s(f"env.kwargs.{key}"), f"env.kwargs.{key}", value,
                              f"unknown environment argument{hint}; valid: {valid_env}")
    for key in ("observe_heading", "observe_radio", "observe_scan", "action_mask"):
        if key in kwargs and not isinstance(kwargs[key], bool):
            raise ConfigError(s(f"env.kwargs.{key}"), f"env.kwargs.{key}", kwargs[key], "must be true or false")
    env_cfg = EnvConfig(id=env["id"], scenario=env["scenario"], reward_weights=rw,
                        step_length=step_length, kwargs=dict(kwargs))
    obs_dim = _observation_dim(kwargs)

    # [quantizer]
    quant = _section(raw, "quantizer", QUANTIZER_DEFAULTS, source, overrides)
    name = quant["name"]
    if name not in QUANTIZERS:
        raise ConfigError(s("quantizer.name"), "quantizer.name", name, f"unknown quantizer; valid: {sorted(QUANTIZERS)}")
    params = quant["params"]
    if not isinstance(params, dict):
        raise ConfigError(s("quantizer.params"), "quantizer.params", params, "must be a table")
    valid_q = [p for p in quantizer_parameters(QUANTIZERS[name]) if p != "seed"]
    for key, value in params.items():
        if key not in valid_q:
            raise ConfigError(s(f"quantizer.params.{key}"), f"quantizer.params.{key}", value,
                              f"unknown parameter of quantizer {name!r}; valid: {valid_q}")
    params = dict(params)
    if "dim" in valid_q:
        params.setdefault("dim", obs_dim)
        if params["dim"] != obs_dim:
            raise ConfigError(s("quantizer.params.dim"), "quantizer.params.dim", params["dim"],
                              f"must equal the observation dimension {obs_dim}")
    try:
        quantizer = make_quantizer(name, **params)
    except (AgentConfigError, TypeError, ValueError) as exc:
        raise ConfigError(s("quantizer.params"), "quantizer.params", params, str(exc)) from None
    if quantizer.dim != obs_dim:
        raise ConfigError(s("quantizer.params"), "quantizer.params", params,
                          f"quantizer dimension {quantizer.dim} != observation dimension {obs_dim}")

    # [agent]
    agent = _section(raw, "agent", None, source, overrides)
    valid_a = [p for p in inspect.signature(HybridQAgent.__init__).parameters if p not in _AGENT_RESERVED]
    for key, value in agent.items():
        if key not in valid_a:
            hint = " (the agent seed is training.seed)" if key == "seed" else ""
            raise ConfigError(s(f"agent.{key}"), f"agent.{key}", value, f"unknown agent argument{hint}; valid: {valid_a}")

    # [training]
    tr = _section(raw, "training", TRAINING_DEFAULTS, source, overrides)
    training = TrainingConfig(
        episodes=_int(s("training.episodes"), "training.episodes", tr["episodes"], 1),
        seed=_int(s("training.seed"), "training.seed", tr["seed"], 0),
        eval_every=_int(s("training.eval_every"), "training.eval_every", tr["eval_every"], 0),
        eval_starts=_int(s("training.eval_starts"), "training.eval_starts", tr["eval_starts"], 1),
        eval_seed=_int(s("training.eval_seed"), "training.eval_seed", tr["eval_seed"], 0),
        checkpoint_every=_int(s("training.checkpoint_every"), "training.checkpoint_every",
                              tr["checkpoint_every"], 0),
        explore_starts=_number(s("training.explore_starts"), "training.explore_starts",
                               tr["explore_starts"]),
        explore_cell_m=_number(s("training.explore_cell_m"), "training.explore_cell_m",
                               tr["explore_cell_m"]),
        explore_until=_int(s("training.explore_until"), "training.explore_until",
                           tr["explore_until"], 0),
        select_starts=_int(s("training.select_starts"), "training.select_starts",
                           tr["select_starts"], 0),
        select_every=_int(s("training.select_every"), "training.select_every",
                          tr["select_every"], 1),
        select_seed=_int(s("training.select_seed"), "training.select_seed", tr["select_seed"], 0),
    )
    if training.select_starts and training.select_seed == training.eval_seed:
        raise ConfigError(s("training.select_seed"), "training.select_seed", training.select_seed,
                          "must differ from training.eval_seed: selecting the policy on the "
                          "evaluation starts would tune on the numbers it is judged by")
    if not 0.0 <= training.explore_starts <= 1.0:
        raise ConfigError(s("training.explore_starts"), "training.explore_starts",
                          training.explore_starts, "must be a probability in [0, 1]")
    if training.explore_cell_m <= 0.0:
        raise ConfigError(s("training.explore_cell_m"), "training.explore_cell_m",
                          training.explore_cell_m, "must be > 0 [m]")

    # build the agent once so that every bad hyperparameter fails now
    import numpy as np
    from gymnasium import spaces

    # a bounded probe box: quantizers that size themselves from the state box (voda's
    # novelty_radius="auto") are checked again against the env's own box when training starts
    box = spaces.Box(0.0, 1.0, shape=(obs_dim,), dtype=np.float32)
    try:
        HybridQAgent(box, spaces.Discrete(8), quantizer, seed=training.seed, **agent)
    except (AgentConfigError, TypeError, ValueError) as exc:
        raise ConfigError(s("agent"), "agent", agent, str(exc)) from None

    return RunConfig(env=env_cfg, quantizer=QuantizerConfig(name, params), agent=dict(agent),
                     training=training, source=source, overrides=tuple(overrides))
