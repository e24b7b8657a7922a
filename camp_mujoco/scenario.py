"""Scenario files: one TOML file describes a warehouse and its radio network.

A scenario composes the two upstream pieces, the `Layout` (geometry) and the `RadioMap`
(signal field), so neither of them needs to know the file format. Shipped scenarios live
in ``data/`` as ``<name>.toml`` with their radio map beside them as ``<name>.radio.npz``;
the map is regenerated from the TOML file when it is missing or stale.

Schema (every key is checked; unknown keys are errors). Units: metres, dBm, dB, GHz, MHz, s.

.. code-block:: toml

    name = "thesis"                  # must equal the file stem for shipped scenarios
    description = "one line"
    seed = 7                         # seeds the shadow fading

    [hall]
    size = [40.0, 40.0]              # [m] extent along x (east) and y (north)
    resolution = 0.2                 # [m] side of a radio-map / occupancy cell
    wall_height = 6.0                # [m] outer walls, rendering only (optional)

    [robot]
    radius = 0.6                     # [m] disc bounding the footprint

    [goal]
    position = [24.0, 32.0]          # [m]
    tolerance = 1.0                  # [m] reached when closer than this

    [start]                          # start region (robot centre), must be free of racks
    min = [2.0, 2.0]
    max = [38.0, 10.0]

    [[shelves]]                      # any number; [[walls]] has the same keys
    name = "rack_1"
    min = [8.0, 16.0]
    max = [18.0, 17.2]
    height = 4.0                     # [m]

    [radio]                          # all optional, defaults in RadioConfig
    model = "InF-SH"                 # InF-SL, InF-DL, InF-SH, InF-DH or InH
    ue_height = 0.5
    noise_figure_db = 9.0
    penetration_loss_db = 0.0
    shadowing = true
    decorrelation_m = 10.0           # optional override
    hysteresis_db = 3.0              # 0..15 in 0.5 dB steps (TS 38.331)
    a3_offset_db = 0.0
    time_to_trigger_s = 0.256        # one of the TS 38.331 values
    measurement_noise_db = 1.0
    max_spectral_efficiency = 7.40625  # [bit/s/Hz] throughput cap (NR 256QAM; LTE: 4.4)

    [[base_stations]]                # at least one
    name = "gnb_west"
    position = [4.0, 30.0]
    height = 6.0
    tx_power_dbm = 24.0              # optional, defaults in BaseStation
    carrier_ghz = 3.5
    bandwidth_mhz = 100.0
    n_prb = 273                      # 12 n_prb x SCS (15..120 kHz) must fit the bandwidth
    antenna_gain_dbi = 0.0

Limits, each a `ScenarioError` naming the field (constants below): at most 1000 walls and
shelves, 1000 cells per side, a 1 MB file and a 4096-cell shadowing FFT embedding;
``decorrelation_m`` <= 100 m; every cell within the path-loss model's distance of every
antenna; ``goal.tolerance`` 0.1..10 m with the goal circle outside the start region;
``a3_offset_db`` -15..15 dB in 0.5 dB steps with ``hysteresis_db + a3_offset_db >= 0``;
``ue_height`` 0.05..10 m, antenna gains -30..40 dBi, ``noise_figure_db`` 0..30 dB,
``penetration_loss_db`` 0..100 dB, ``bandwidth_mhz`` up to 400, ``n_prb`` up to 275 and
fitting the channel at 15 kHz or more, ``max_spectral_efficiency`` up to 10 bit/s/Hz.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from camp_mujoco.radio.config import PATH_LOSS_MODELS, BaseStation, RadioConfig
from camp_mujoco.resources import data_dir
from camp_mujoco.world.layout import Box, Goal, Layout, Rect

__all__ = [
    "DEFAULT_SCENARIO",
    "Scenario",
    "ScenarioError",
    "list_scenarios",
    "load_scenario",
    "resolve_scenario_path",
    "scenario_digest",
    "scenario_label",
]

#: The scenario used when none is named (``"default"`` is an alias for it).
DEFAULT_SCENARIO = "thesis"

#: Time-to-trigger values allowed by TS 38.331 [s].
TTT_VALUES_S = (0.0, 0.04, 0.064, 0.08, 0.1, 0.128, 0.16, 0.256, 0.32, 0.48, 0.512, 0.64,
                1.024, 1.28, 2.56, 5.12)

#: Carrier-frequency validity of the TR 38.901 indoor models [GHz].
CARRIER_RANGE_GHZ = (0.5, 100.0)

#: Accepted total transmit power of an indoor gNB [dBm].
TX_POWER_RANGE_DBM = (0.0, 50.0)

MAX_GRID_CELLS_PER_SIDE = 1000

#: Largest resource-block count of an NR carrier (TS 38.101-1/-2 transmission bandwidths).
MAX_N_PRB = 275

#: Caps that bound the memory and time of loading a scenario and building its radio map
#: (the line-of-sight ray casting costs cells x obstacles; the shadowing FFT embeds the
#: grid plus 3 decorrelation distances per side).
MAX_OBSTACLES = 1000
MAX_FILE_BYTES = 1_000_000
MAX_DECORRELATION_M = 100.0
MAX_SHADOWING_EMBEDDING = 4096  # cells per side of the FFT embedding
MAX_SEED = 2**63 - 1

#: Plausible ranges of the remaining physical fields (closed intervals).
GOAL_TOLERANCE_RANGE_M = (0.1, 10.0)  # below 0.1 m a 20 ms control tick can skip the goal
UE_HEIGHT_RANGE_M = (0.05, 10.0)
ANTENNA_GAIN_RANGE_DBI = (-30.0, 40.0)
NOISE_FIGURE_RANGE_DB = (0.0, 30.0)
PENETRATION_LOSS_RANGE_DB = (0.0, 100.0)
MEASUREMENT_NOISE_RANGE_DB = (0.0, 30.0)  # lower end exclusive
A3_OFFSET_RANGE_DB = (-15.0, 15.0)  # TS 38.331 a3-Offset, 0.5 dB steps
BANDWIDTH_RANGE_MHZ = (0.0, 400.0)  # lower end exclusive; 400 MHz: the widest NR channel

#: Upper bound of ``radio.max_spectral_efficiency``: single-layer 1024QAM at rate 948/1024
#: (TS 38.214 Table 5.1.3.1-4) is 9.26 bit/s/Hz [bit/s/Hz].
MAX_SPECTRAL_EFFICIENCY = 10.0


class ScenarioError(ValueError):
    """A scenario file is malformed. Names the file, the field and the offending value."""

    def __init__(self, path: Path | str, field: str, value: Any, problem: str):
        self.path, self.field, self.value, self.problem = str(path), field, value, problem
        super().__init__(f"{path}: field '{field}' = {_short_repr(value)}: {problem}")


def _short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters (a 400-digit integer or a long list
    keeps the message on one readable line)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**limit:
        return f"<integer of about {int(value.bit_length() * 0.30103) + 1} digits>"
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


_TOP_KEYS = {"name", "description", "seed", "hall", "robot", "goal", "start", "shelves",
             "walls", "radio", "base_stations"}
_HALL_KEYS = {"size", "resolution", "wall_height"}
_BOX_KEYS = {"name", "min", "max", "height"}
_STATION_KEYS = {"name", "position", "height", "tx_power_dbm", "carrier_ghz", "bandwidth_mhz",
                 "n_prb", "antenna_gain_dbi"}
_RADIO_KEYS = set(RadioConfig.__dataclass_fields__)


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario.

    Attributes:
        name: scenario name.
        description: one-line description.
        path: the TOML file it was read from.
        seed: seed of the shadow-fading realisation.
        layout: the warehouse geometry.
        base_stations: the cells, in file order (cell index = position in this tuple).
        radio_config: propagation and handover parameters.
        hash: SHA-256 of the parsed content (independent of comments and formatting); a
            radio map records the hash of the scenario it was built from.
    """

    name: str
    description: str
    path: Path
    seed: int
    layout: Layout
    base_stations: tuple[BaseStation, ...]
    radio_config: RadioConfig
    hash: str

    @property
    def radio_map_path(self) -> Path:
        """Where this scenario's radio map is stored: beside the TOML file."""
        return self.path.with_name(self.path.stem + ".radio.npz")

    @cached_property
    def radio_map(self):  # -> RadioMap (imported lazily: the radio package is heavier)
        """The radio map: loaded from `radio_map_path` when it matches this file's hash and
        its grid, cells and parameters are this scenario's (`stored_map_mismatch`), built
        from the file otherwise (a stale, foreign or missing map is never used)."""
        stored = self.radio_map_path
        if stored.is_file():
            from camp_mujoco.radio.io import load_radio_map

            radio_map = load_radio_map(stored)
            if self.stored_map_mismatch(radio_map) is None:
                return radio_map
        return self.build_radio_map()

    def stored_map_mismatch(self, radio_map) -> str | None:
        """Why ``radio_map`` is not this scenario's map (None if it is): a different
        scenario hash, grid (shape, cell centres), cell names or any model, shadowing or
        handover parameter recorded in its metadata."""
        import numpy as np

        meta = radio_map.metadata
        if meta.get("scenario_hash") != self.hash:
            return "scenario_hash"
        layout = self.layout
        if radio_map.shape != layout.shape:
            return f"grid {radio_map.shape} != {layout.shape}"
        if not (np.allclose(radio_map.x, layout.x_centers, rtol=0, atol=1e-9)
                and np.allclose(radio_map.y, layout.y_centers, rtol=0, atol=1e-9)):
            return "cell centres"
        if tuple(radio_map.cell_names) != tuple(b.name for b in self.base_stations):
            return "cell names"
        cfg = self.radio_config
        expected = {
            "source": "model", "model": cfg.model, "seed": self.seed,
            "ue_height_m": cfg.ue_height, "penetration_loss_db": cfg.penetration_loss_db,
            "shadowing": int(cfg.shadowing),
            "decorrelation_m": (cfg.decorrelation_m if cfg.decorrelation_m is not None
                                else "standard"),
            "resolution_m": layout.resolution, "hysteresis_db": cfg.hysteresis_db,
            "a3_offset_db": cfg.a3_offset_db, "time_to_trigger_s": cfg.time_to_trigger_s,
            "measurement_noise_db": cfg.measurement_noise_db,
            "noise_figure_db": cfg.noise_figure_db,
            "max_spectral_efficiency": cfg.max_spectral_efficiency,
        }
        for key, value in expected.items():
            got = meta.get(key)
            same = (got == value if isinstance(value, str) or isinstance(got, str)
                    else got is not None and abs(float(got) - float(value)) <= 1e-12)
            if not same:
                return f"metadata {key} = {got!r}, scenario has {value!r}"
        return None

    def build_radio_map(self):
        """Compute the radio map from the scenario (deterministic for a given seed)."""
        from camp_mujoco.radio.radiomap import RadioMap

        return RadioMap.build(self.layout, self.base_stations, self.radio_config,
                              seed=self.seed, scenario_hash=self.hash)


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios, sorted."""
    return sorted(p.stem for p in data_dir().glob("*.toml"))


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """Map a shipped scenario name (or ``"default"``) or a path to a TOML file."""
    text = str(name_or_path)
    if text == "default":
        text = DEFAULT_SCENARIO
    candidate = Path(text)
    if candidate.suffix == ".toml" or candidate.is_file():
        if not candidate.is_file():
            raise FileNotFoundError(f"scenario file not found: {candidate}")
        return candidate.resolve()
    shipped = data_dir() / f"{text}.toml"
    if shipped.is_file():
        return shipped
    raise ScenarioError(text, "name", text,
                        f"no such shipped scenario; known: {', '.join(list_scenarios())}")


def _read_raw(path: Path) -> dict:
    """The parsed TOML table of a scenario file (not validated); a file over
    `MAX_FILE_BYTES` is refused before parsing (TOML parsing is the slow part)."""
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ScenarioError(path, "<file>", f"<{size} bytes>",
                            f"larger than {MAX_FILE_BYTES} bytes ({MAX_OBSTACLES} racks take "
                            "about 100 kB)")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "<file>", None, f"not UTF-8 text: {exc}") from None
    except (tomllib.TOMLDecodeError, ValueError) as exc:  # ValueError: a >4300-digit number
        raise ScenarioError(path, "<file>", None, f"not valid TOML: {exc}") from None


def _content_hash(raw: dict) -> str:
    """SHA-256 (hex) of a parsed scenario table: comments, key order and formatting do not
    count, nor the file's name or location."""
    canonical = json.dumps(raw, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(canonical.encode()).hexdigest()


def scenario_digest(name_or_path: str | Path) -> str:
    """The content hash of a scenario (shipped name or TOML path) without validating it:
    equal to ``load_scenario(name_or_path).hash`` for a valid file. Run keys and resume
    checks use it, so an edited scenario never reuses results computed on the old one,
    while renaming or moving the file changes nothing.

    Raises:
        ScenarioError: unknown name or not valid TOML.
        FileNotFoundError: if a given path does not exist.
    """
    return _content_hash(_read_raw(resolve_scenario_path(name_or_path)))


def scenario_label(name_or_path: str | Path) -> str:
    """The scenario's name for tables and file names: a shipped name as it is, a TOML path
    by its file stem; always one safe file-name component (letters, digits, ``-``, ``_``,
    ``.``; no leading dot)."""
    import re

    text = str(name_or_path)
    stem = Path(text).stem if ("/" in text or "\\" in text or text.endswith(".toml")) else text
    label = re.sub(r"[^A-Za-z0-9_.-]", "_", stem).lstrip(".")
    return label or "scenario"


def load_scenario(name_or_path: str | Path = DEFAULT_SCENARIO) -> Scenario:
    """Read and validate a scenario by shipped name or TOML path.

    The radio map is loaded on first access of ``Scenario.radio_map``.

    Raises:
        ScenarioError: on any malformed, unknown or inconsistent field.
        FileNotFoundError: if a given path does not exist.
    """
    path = resolve_scenario_path(name_or_path)
    return _Parser(path).parse(_read_raw(path))


def _finite(value: int | float) -> bool:
    """True for a finite number that converts to float (a 400-digit integer does not)."""
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


class _Parser:
    """Turns the raw TOML dictionary into validated objects, naming the field on error."""

    def __init__(self, path: Path):
        self.path = path

    def error(self, field: str, value: Any, problem: str) -> ScenarioError:
        return ScenarioError(self.path, field, value, problem)

    # ---------------------------------------------------------------- helpers
    def table(self, raw: dict, key: str, allowed: set[str], required: bool = True) -> dict:
        value = raw.get(key)
        if value is None:
            if required:
                raise self.error(key, None, "missing table")
            return {}
        if not isinstance(value, dict):
            raise self.error(key, value, "must be a table")
        self.check_keys(value, allowed, key)
        return value

    def check_keys(self, table: dict, allowed: set[str], prefix: str) -> None:
        for key in table:
            if key not in allowed:
                name = f"{prefix}.{key}" if prefix else key
                raise self.error(name, table[key],
                                 f"unknown key (allowed: {', '.join(sorted(allowed))})")

    def number(self, table: dict, key: str, prefix: str, default: float | None = None,
               positive: bool = False, minimum: float | None = None,
               within: tuple[float, float] | None = None) -> float:
        """A finite number; ``within`` = (lo, hi) a closed range (``positive``: lo open)."""
        name = f"{prefix}.{key}"
        if key not in table:
            if default is None:
                raise self.error(name, None, "missing")
            return default
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(name, value, "must be a number")
        if not _finite(value):
            raise self.error(name, value, "must be finite (and fit a 64-bit float)")
        if positive and value <= 0:
            raise self.error(name, value, "must be > 0")
        if minimum is not None and value < minimum:
            raise self.error(name, value, f"must be >= {minimum}")
        if within is not None and not within[0] <= value <= within[1]:
            raise self.error(name, value, f"must lie in [{within[0]:g}, {within[1]:g}]")
        return float(value)

    def pair(self, table: dict, key: str, prefix: str) -> tuple[float, float]:
        name = f"{prefix}.{key}"
        value = table.get(key)
        if value is None:
            raise self.error(name, None, "missing")
        if (not isinstance(value, list) or len(value) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
                or not all(_finite(v) for v in value)):
            raise self.error(name, value, "must be a list of two finite numbers [x, y]")
        return float(value[0]), float(value[1])

    def string(self, table: dict, key: str, prefix: str, default: str | None = None) -> str:
        name = f"{prefix}.{key}" if prefix else key
        value = table.get(key, default)
        if not isinstance(value, str) or not value:
            raise self.error(name, value, "must be a non-empty string")
        return value

    # ------------------------------------------------------------------ parse
    def parse(self, raw: dict) -> Scenario:
        self.check_keys(raw, _TOP_KEYS, "")
        name = self.string(raw, "name", "")
        description = self.string(raw, "description", "")
        seed = raw.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise self.error("seed", seed, f"must be an integer in [0, {MAX_SEED}]")

        hall = self.table(raw, "hall", _HALL_KEYS)
        width, depth = self.pair(hall, "size", "hall")
        if width <= 0 or depth <= 0:
            raise self.error("hall.size", [width, depth], "both sides must be > 0")
        resolution = self.number(hall, "resolution", "hall", positive=True)
        if max(width, depth) / resolution > MAX_GRID_CELLS_PER_SIDE:
            raise self.error("hall.resolution", resolution,
                             f"gives more than {MAX_GRID_CELLS_PER_SIDE} cells per side")
        for side, extent in (("x", width), ("y", depth)):
            cells = extent / resolution
            if abs(cells - round(cells)) > 1e-6:
                raise self.error("hall.resolution", resolution,
                                 f"must divide the hall size along {side} ({extent} m)")
        wall_height = self.number(hall, "wall_height", "hall", default=4.0, positive=True)

        robot = self.table(raw, "robot", {"radius"})
        radius = self.number(robot, "radius", "robot", positive=True)

        walls = self.boxes(raw, "walls", "wall", width, depth)
        shelves = self.boxes(raw, "shelves", "shelf", width, depth)
        obstacles = walls + shelves
        self.check_unique_names(raw)

        start_t = self.table(raw, "start", {"min", "max"})
        (sx0, sy0), (sx1, sy1) = self.pair(start_t, "min", "start"), self.pair(start_t, "max", "start")
        start = Rect(sx0, sy0, sx1, sy1)
        if not (0 <= sx0 < sx1 <= width and 0 <= sy0 < sy1 <= depth):
            raise self.error("start", [[sx0, sy0], [sx1, sy1]],
                             "must satisfy 0 <= min < max <= hall size")
        for b in obstacles:
            if start.overlaps(b):
                raise self.error("start", [[sx0, sy0], [sx1, sy1]],
                                 f"overlaps {b.kind} '{b.name}'")

        goal_t = self.table(raw, "goal", {"position", "tolerance"})
        gx, gy = self.pair(goal_t, "position", "goal")
        tolerance = self.number(goal_t, "tolerance", "goal", within=GOAL_TOLERANCE_RANGE_M)
        goal = Goal(gx, gy, tolerance)
        nearest_x, nearest_y = min(max(gx, sx0), sx1), min(max(gy, sy0), sy1)
        if math.hypot(gx - nearest_x, gy - nearest_y) <= tolerance:
            raise self.error("goal.position", [gx, gy],
                             f"the goal circle (tolerance {tolerance:g} m) reaches into the "
                             "start region: an episode could start at the goal")

        layout = Layout(width=width, depth=depth, resolution=resolution, obstacles=obstacles,
                        start_region=start, goal=goal, robot_radius=radius,
                        wall_height=wall_height)
        if layout.clearance([[gx, gy]])[0] < radius:
            hit = [b.name for b in obstacles if b.contains([gx, gy])]
            where = f"inside {hit[0]!r}" if hit else "closer than the robot radius to an obstacle or wall"
            raise self.error("goal.position", [gx, gy], f"unreachable: {where}")
        self.check_start_has_room(layout)
        self.check_goal_reachable(layout)

        radio = self.radio(raw)
        self.check_shadowing_size(layout, radio)
        stations = self.stations(raw, layout, radio)

        return Scenario(name=name, description=description, path=self.path, seed=seed,
                        layout=layout, base_stations=stations, radio_config=radio,
                        hash=_content_hash(raw))

    def check_unique_names(self, raw: dict) -> None:
        """Obstacle names are unique across walls and shelves (one pass, a set)."""
        seen: dict[str, str] = {}
        for key, kind in (("walls", "wall"), ("shelves", "shelf")):
            for i, item in enumerate(raw.get(key, [])):
                name = item.get("name", f"{kind}_{i}")
                if name in seen:
                    raise self.error(f"{key}[{i}].name", name,
                                     f"duplicate obstacle name (also {seen[name]})")
                seen[name] = f"{key}[{i}]"

    def check_shadowing_size(self, layout: Layout, radio: RadioConfig) -> None:
        """The FFT embedding of the shadowing field stays within `MAX_SHADOWING_EMBEDDING`."""
        if not radio.shadowing:
            return
        d_cor = radio.decorrelation_m if radio.decorrelation_m is not None else 10.0
        side = 2 * max(layout.shape) + math.ceil(3.0 * d_cor / layout.resolution)
        if side > MAX_SHADOWING_EMBEDDING:
            field = "radio.decorrelation_m" if radio.decorrelation_m is not None else "hall.resolution"
            value = radio.decorrelation_m if radio.decorrelation_m is not None else layout.resolution
            raise self.error(field, value,
                             f"the shadowing field would need a {side} x {side} FFT embedding "
                             f"(2 x cells per side + 3 decorrelation distances); the cap is "
                             f"{MAX_SHADOWING_EMBEDDING}: use a coarser resolution or a shorter "
                             "decorrelation distance")

    def check_start_has_room(self, layout: Layout) -> None:
        region = layout.start_region
        xs = [region.xmin + (region.xmax - region.xmin) * t for t in (0.25, 0.5, 0.75)]
        ys = [region.ymin + (region.ymax - region.ymin) * t for t in (0.25, 0.5, 0.75)]
        if layout.in_collision([[x, y] for x in xs for y in ys]).all():
            raise self.error("start", [[region.xmin, region.ymin], [region.xmax, region.ymax]],
                             "no collision-free robot position in the start region")

    def check_goal_reachable(self, layout: Layout) -> None:
        from scipy import ndimage

        free = ~layout.occupancy(inflate=True)
        labels, _ = ndimage.label(free)  # 4-connected free cells
        goal_label = labels[tuple(layout.to_cell(layout.goal.xy))]
        centers = layout.cell_centers()
        in_start = layout.start_region.contains(centers) & free
        if goal_label == 0 or not (labels[in_start] == goal_label).any():
            g = layout.goal
            raise self.error("goal.position", [g.x, g.y],
                             "not reachable from the start region by a robot of this radius")

    def boxes(self, raw: dict, key: str, kind: str, width: float, depth: float) -> tuple[Box, ...]:
        items = raw.get(key, [])
        if not isinstance(items, list):
            raise self.error(key, items, f"must be an array of tables ([[{key}]])")
        walls = raw.get("walls", [])
        total = len(items) + (len(walls) if key == "shelves" and isinstance(walls, list) else 0)
        if total > MAX_OBSTACLES:
            raise self.error(key, f"<{len(items)} tables>",
                             f"more than {MAX_OBSTACLES} walls and shelves in all (the radio "
                             "map's line-of-sight test costs cells x obstacles)")
        out = []
        for i, item in enumerate(items):
            prefix = f"{key}[{i}]"
            if not isinstance(item, dict):
                raise self.error(prefix, item, "must be a table")
            self.check_keys(item, _BOX_KEYS, prefix)
            name = self.string(item, "name", prefix, default=f"{kind}_{i}")
            (x0, y0), (x1, y1) = self.pair(item, "min", prefix), self.pair(item, "max", prefix)
            if not (x0 < x1 and y0 < y1):
                raise self.error(f"{prefix}.max", [x1, y1], f"must exceed min {[x0, y0]}")
            if not (0 <= x0 and x1 <= width and 0 <= y0 and y1 <= depth):
                raise self.error(prefix, [[x0, y0], [x1, y1]],
                                 f"{kind} '{name}' lies outside the hall [0, {width}] x [0, {depth}]")
            height = self.number(item, "height", prefix, positive=True)
            out.append(Box(x0, y0, x1, y1, height=height, name=name, kind=kind))
        return tuple(out)

    def radio(self, raw: dict) -> RadioConfig:
        t = self.table(raw, "radio", _RADIO_KEYS, required=False)
        defaults = RadioConfig()
        model = t.get("model", defaults.model)
        if model not in PATH_LOSS_MODELS:
            raise self.error("radio.model", model, f"must be one of {', '.join(PATH_LOSS_MODELS)}")
        shadowing = t.get("shadowing", defaults.shadowing)
        if not isinstance(shadowing, bool):
            raise self.error("radio.shadowing", shadowing, "must be true or false")
        values: dict[str, Any] = {"model": model, "shadowing": shadowing}
        ranges = {"ue_height": UE_HEIGHT_RANGE_M, "ue_antenna_gain_dbi": ANTENNA_GAIN_RANGE_DBI,
                  "noise_figure_db": NOISE_FIGURE_RANGE_DB,
                  "penetration_loss_db": PENETRATION_LOSS_RANGE_DB,
                  "a3_offset_db": A3_OFFSET_RANGE_DB,
                  "measurement_noise_db": MEASUREMENT_NOISE_RANGE_DB}
        for key in ("ue_height", "ue_antenna_gain_dbi", "noise_figure_db", "penetration_loss_db",
                    "hysteresis_db", "a3_offset_db", "time_to_trigger_s", "measurement_noise_db",
                    "max_spectral_efficiency"):
            values[key] = self.number(t, key, "radio", default=getattr(defaults, key),
                                      within=ranges.get(key))
        if "decorrelation_m" in t:
            values["decorrelation_m"] = self.number(t, "decorrelation_m", "radio", positive=True,
                                                    within=(0.0, MAX_DECORRELATION_M))
        off = values["a3_offset_db"]
        if abs(off * 2 - round(off * 2)) > 1e-9:
            raise self.error("radio.a3_offset_db", off, "must be on the 0.5 dB grid (TS 38.331)")
        se = values["max_spectral_efficiency"]
        if not 0 < se <= MAX_SPECTRAL_EFFICIENCY:
            raise self.error("radio.max_spectral_efficiency", se,
                             f"must be > 0 and <= {MAX_SPECTRAL_EFFICIENCY} bit/s/Hz")
        if values["measurement_noise_db"] <= 0:
            raise self.error("radio.measurement_noise_db", values["measurement_noise_db"], "must be > 0")
        hys = values["hysteresis_db"]
        if not (0 <= hys <= 15 and abs(hys * 2 - round(hys * 2)) < 1e-9):
            raise self.error("radio.hysteresis_db", hys, "must be 0..15 dB in 0.5 dB steps (TS 38.331)")
        if hys + off < 0:
            raise self.error("radio.a3_offset_db", off,
                             f"hysteresis_db + a3_offset_db must be >= 0 (here {hys + off:g} dB): "
                             "with a negative sum two equally strong cells hand over back and forth")
        ttt = values["time_to_trigger_s"]
        if not any(abs(ttt - v) < 1e-9 for v in TTT_VALUES_S):
            raise self.error("radio.time_to_trigger_s", ttt,
                             f"must be one of the TS 38.331 values {TTT_VALUES_S}")
        return RadioConfig(**values)

    def stations(self, raw: dict, layout: Layout, radio: RadioConfig) -> tuple[BaseStation, ...]:
        items = raw.get("base_stations")
        if not isinstance(items, list) or not items:
            raise self.error("base_stations", items, "needs at least one [[base_stations]] table")
        out = []
        defaults = BaseStation(name="", x=0.0, y=0.0, height=1.0)
        for i, item in enumerate(items):
            prefix = f"base_stations[{i}]"
            if not isinstance(item, dict):
                raise self.error(prefix, item, "must be a table")
            self.check_keys(item, _STATION_KEYS, prefix)
            name = self.string(item, "name", prefix)
            if any(s.name == name for s in out):
                raise self.error(f"{prefix}.name", name, "duplicate cell name")
            x, y = self.pair(item, "position", prefix)
            if not (0 < x < layout.width and 0 < y < layout.depth):
                raise self.error(f"{prefix}.position", [x, y], "must lie inside the hall")
            height = self.number(item, "height", prefix, positive=True)
            self.check_distances(f"{prefix}.position", (x, y, height), layout, radio)
            for b in layout.obstacles:
                if b.contains([x, y]) and height <= b.height:
                    raise self.error(f"{prefix}.position", [x, y],
                                     f"antenna is inside {b.kind} '{b.name}' (height {b.height} m)")
            power = self.number(item, "tx_power_dbm", prefix, default=defaults.tx_power_dbm)
            lo, hi = TX_POWER_RANGE_DBM
            if not (lo < power <= hi):
                raise self.error(f"{prefix}.tx_power_dbm", power,
                                 f"must be > {lo} dBm and <= {hi} dBm (non-positive or implausible power)")
            fc = self.number(item, "carrier_ghz", prefix, default=defaults.carrier_ghz)
            if not (CARRIER_RANGE_GHZ[0] <= fc <= CARRIER_RANGE_GHZ[1]):
                raise self.error(f"{prefix}.carrier_ghz", fc,
                                 f"outside the {radio.model} model's range {CARRIER_RANGE_GHZ} GHz")
            bandwidth = self.number(item, "bandwidth_mhz", prefix, default=defaults.bandwidth_mhz,
                                    positive=True, within=BANDWIDTH_RANGE_MHZ)
            n_prb = item.get("n_prb", defaults.n_prb)
            if isinstance(n_prb, bool) or not isinstance(n_prb, int) or n_prb <= 0:
                raise self.error(f"{prefix}.n_prb", n_prb, "must be a positive integer")
            if n_prb > MAX_N_PRB or 12 * n_prb * 15e3 > bandwidth * 1e6 * (1 + 1e-9):
                raise self.error(f"{prefix}.n_prb", n_prb,
                                 f"must be <= {MAX_N_PRB} (TS 38.101) and its 12 x 15 kHz "
                                 f"subcarriers must fit the {bandwidth} MHz channel")
            gain = self.number(item, "antenna_gain_dbi", prefix, default=defaults.antenna_gain_dbi,
                               within=ANTENNA_GAIN_RANGE_DBI)
            out.append(BaseStation(name=name, x=x, y=y, height=height, tx_power_dbm=power,
                                   carrier_ghz=fc, bandwidth_mhz=bandwidth, n_prb=n_prb,
                                   antenna_gain_dbi=gain))
        return tuple(out)

    def check_distances(self, field: str, antenna: tuple[float, float, float], layout: Layout,
                        radio: RadioConfig) -> None:
        """Every grid cell lies within the path-loss model's validity distance of the
        antenna (TR 38.901: 600 m for InF, 150 m for InH), so the map can be built."""
        from camp_mujoco.radio.pathloss import distance_range_m

        x, y, h = antenna
        d_max = distance_range_m(radio.model)[1]
        far = math.hypot(max(x, layout.width - x), max(y, layout.depth - y), h - radio.ue_height)
        if far > d_max:
            raise self.error(field, [x, y],
                             f"the farthest point of the hall is {far:.4g} m from this antenna "
                             f"(at ue_height {radio.ue_height:g} m), beyond the {radio.model} "
                             f"model's {d_max:g} m")
