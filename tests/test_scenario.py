"""Scenario files: the shipped ones load, and every kind of bad input names file, field, value."""

import re
from pathlib import Path

import pytest

from camp_mujoco.resources import data_dir
from camp_mujoco.scenario import (DEFAULT_SCENARIO, ScenarioError, list_scenarios,
                                  load_scenario)

SHIPPED = ["dead_zone", "dense_aisles", "long_hall", "open_hall", "thesis", "three_cell"]


def test_six_shipped_scenarios_load():
    assert list_scenarios() == SHIPPED
    for name in SHIPPED:
        scenario = load_scenario(name)
        assert scenario.name == name
        assert scenario.description and "\n" not in scenario.description
        ny, nx = scenario.layout.shape
        assert 40 <= ny <= 250 and 150 <= nx <= 250  # about 200 x 200 cells
        assert 15 <= max(scenario.layout.width, scenario.layout.depth) <= 80
    assert len(load_scenario("three_cell").base_stations) == 3


def test_default_alias_and_path():
    by_alias = load_scenario("default")
    assert by_alias.name == DEFAULT_SCENARIO
    by_path = load_scenario(data_dir() / f"{DEFAULT_SCENARIO}.toml")
    assert by_path.hash == by_alias.hash


def test_thesis_goal_at_60_80_percent():
    layout = load_scenario("thesis").layout
    assert layout.goal.x / layout.width == pytest.approx(0.6)
    assert layout.goal.y / layout.depth == pytest.approx(0.8)


def test_hash_ignores_comments_and_formatting(tmp_path):
    src = (data_dir() / "open_hall.toml").read_text()
    copy = tmp_path / "copy.toml"
    copy.write_text("# a comment\n" + src.replace(" = ", "=  "))
    assert load_scenario(copy).hash == load_scenario("open_hall").hash


BASE = (data_dir() / "open_hall.toml").read_text()


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def _sub(old: str, new: str, count: int = 1) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, count)


BAD_CASES = {
    "unknown top-level key": ("colour = 'red'\n" + BASE, "colour", "red"),
    "unknown shelf key": (_sub('height = 3.0', 'height = 3.0\nweight = 9', 1),
                          "shelves[0].weight", "9"),
    "shelf outside the hall": (_sub("max = [24.0, 15.2]", "max = [44.0, 15.2]"),
                               "shelves[0]", "44.0"),
    "start overlaps a shelf": (_sub("max = [12.0, 38.0]", "max = [20.0, 38.0]"),
                               "start", "rack_center_south"),
    "goal inside a shelf": (_sub("position = [32.0, 30.0]", "position = [20.0, 14.5]"),
                            "goal.position", "rack_center_south"),
    "goal too close to a wall": (_sub("position = [32.0, 30.0]", "position = [39.7, 30.0]"),
                                 "goal.position", "39.7"),
    "base station inside a wall": (
        BASE.replace("[radio]", '[[walls]]\nname = "partition"\nmin = [5.0, 5.0]\n'
                                'max = [7.0, 7.0]\nheight = 6.0\n\n[radio]')
            .replace("max = [12.0, 38.0]", "max = [12.0, 4.0]"),
        "base_stations[0].position", "partition"),
    "non-positive power": (_sub("height = 4.0\n", "height = 4.0\ntx_power_dbm = -3.0\n"),
                           "base_stations[0].tx_power_dbm", "-3.0"),
    "frequency outside the model's range": (
        _sub("height = 4.0\n", "height = 4.0\ncarrier_ghz = 120.0\n"),
        "base_stations[0].carrier_ghz", "120.0"),
    "unknown radio model": (_sub('model = "InF-SL"', 'model = "UMa"'), "radio.model", "UMa"),
    "hysteresis off the 0.5 dB grid": (_sub("hysteresis_db = 3.0", "hysteresis_db = 3.2"),
                                       "radio.hysteresis_db", "3.2"),
    "time to trigger not a 38.331 value": (
        _sub("hysteresis_db = 3.0", "hysteresis_db = 3.0\ntime_to_trigger_s = 0.3"),
        "radio.time_to_trigger_s", "0.3"),
    "negative robot radius": (_sub("radius = 0.6", "radius = -0.6"), "robot.radius", "-0.6"),
    "resolution does not divide the hall": (_sub("resolution = 0.2", "resolution = 0.3"),
                                            "hall.resolution", "0.3"),
    "nan in a position": (_sub("position = [32.0, 30.0]", "position = [nan, 30.0]"),
                          "goal.position", "nan"),
    "string where a number is expected": (_sub("tolerance = 1.0", 'tolerance = "wide"'),
                                          "goal.tolerance", "wide"),
    "no base station": (BASE.split("[[base_stations]]")[0], "base_stations", "None"),
    "duplicate cell name": (BASE.replace('"gnb_northeast"', '"gnb_southwest"'),
                            "base_stations[1].name", "gnb_southwest"),
    "goal walled off": (
        BASE.replace("[radio]", '[[walls]]\nname = "cage"\nmin = [26.0, 0.0]\n'
                                'max = [27.0, 40.0]\nheight = 6.0\n\n[radio]'),
        "goal.position", "not reachable"),
    "not TOML at all": ("name = \n[[[", "<file>", "not valid TOML"),
    # issue #15 items 11 and 22
    "n_prb 1e22": (_sub("height = 4.0\n", "height = 4.0\nn_prb = 10000000000000000000\n"),
                   "base_stations[0].n_prb", "10000000000000000000"),
    "n_prb that does not fit the channel": (
        _sub("height = 4.0\n", "height = 4.0\nbandwidth_mhz = 20.0\n"),
        "base_stations[0].n_prb", "273"),
    "400-digit integer": (_sub("tolerance = 1.0", "tolerance = 1" + "0" * 400),
                          "goal.tolerance", "digits"),
    "400-digit integer in a pair": (_sub("position = [32.0, 30.0]", "position = [3" + "0" * 400
                                         + ", 30.0]"), "goal.position", "finite numbers"),
    "5000-digit integer": (_sub("seed = 11", "seed = 1" + "0" * 5000), "<file>", "not valid TOML"),
    "negative a3 offset below -hysteresis": (_sub("hysteresis_db = 3.0",
                                                  "hysteresis_db = 3.0\na3_offset_db = -4.0"),
                                             "radio.a3_offset_db", "-4.0"),
    "a3 offset 1e6": (_sub("hysteresis_db = 3.0", "hysteresis_db = 3.0\na3_offset_db = 1e6"),
                      "radio.a3_offset_db", "1000000.0"),
    "a3 offset off the 0.5 dB grid": (_sub("hysteresis_db = 3.0",
                                           "hysteresis_db = 3.0\na3_offset_db = 0.3"),
                                      "radio.a3_offset_db", "0.3"),
    "ue height 1e6": (_sub("ue_height = 0.5", "ue_height = 1e6"), "radio.ue_height", "1000000.0"),
    "antenna gain 1e300": (_sub("height = 4.0\n", "height = 4.0\nantenna_gain_dbi = 1e300\n"),
                           "base_stations[0].antenna_gain_dbi", "1e+300"),
    "antenna gain 500 dBi": (_sub("height = 4.0\n", "height = 4.0\nantenna_gain_dbi = 500\n"),
                             "base_stations[0].antenna_gain_dbi", "500"),
    "noise figure -200 dB": (_sub("ue_height = 0.5", "ue_height = 0.5\nnoise_figure_db = -200"),
                             "radio.noise_figure_db", "-200"),
    "duplicate rack name": (BASE.replace('"rack_center_north"', '"rack_center_south"'),
                            "shelves[1].name", "rack_center_south"),
    "goal tolerance 1e6": (_sub("tolerance = 1.0", "tolerance = 1e6"), "goal.tolerance", "1000000.0"),
    "goal tolerance 1e-9": (_sub("tolerance = 1.0", "tolerance = 1e-9"), "goal.tolerance", "1e-09"),
    "goal inside the start region": (_sub("position = [32.0, 30.0]", "position = [8.0, 20.0]"),
                                     "goal.position", "start region"),
    "decorrelation 10 km": (_sub("ue_height = 0.5", "ue_height = 0.5\ndecorrelation_m = 10000.0"),
                            "radio.decorrelation_m", "10000.0"),
    "hall beyond the model's range": (
        _sub("size = [40.0, 40.0]\nresolution = 0.2", "size = [4000.0, 4000.0]\nresolution = 4.0"),
        "base_stations[0].position", "600 m"),
    "too many racks": (BASE.replace("[radio]", "".join(
        f'[[shelves]]\nname = "r{i}"\nmin = [{14 + i % 30 * 0.5}, {2 + i // 30 * 0.5}]\n'
        f'max = [{14.2 + i % 30 * 0.5}, {2.2 + i // 30 * 0.5}]\nheight = 1.0\n\n'
        for i in range(1001)) + "[radio]"), "shelves", "1000"),
    "file over 1 MB": (BASE + "# " + "x" * 1_000_000 + "\n", "<file>", "bytes"),
    "spectral-efficiency cap of 0": (
        _sub("hysteresis_db = 3.0", "hysteresis_db = 3.0\nmax_spectral_efficiency = 0.0"),
        "radio.max_spectral_efficiency", "0.0"),
}


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_bad_scenario_names_file_field_and_value(tmp_path, case):
    text, field, value = BAD_CASES[case]
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message
    assert f"'{field}'" in message, message
    assert value in message, message
    assert info.value.field == field


def test_unknown_scenario_name_lists_the_known_ones():
    with pytest.raises(ScenarioError, match=re.escape("thesis")):
        load_scenario("no_such_hall")


def test_missing_path_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_scenario(tmp_path / "missing.toml")


def test_spectral_efficiency_cap_is_read_from_the_file(tmp_path):
    path = _write(tmp_path, _sub("hysteresis_db = 3.0",
                                 "hysteresis_db = 3.0\nmax_spectral_efficiency = 4.4"))
    assert load_scenario(path).radio_config.max_spectral_efficiency == 4.4
    assert load_scenario("open_hall").radio_config.max_spectral_efficiency == 8 * 948 / 1024


def _crop(rm, ny):
    from dataclasses import replace

    fields = {n: getattr(rm, n)[..., :ny, :] for n in (
        "rsrp_dbm", "los", "serving_cell", "handover_region", "handover_probability",
        "sinr_db", "throughput_mbps")}
    return replace(rm, y=rm.y[:ny], **fields)


TAMPER = {
    "wrong grid (200 x 100 for 200 x 200)": lambda rm: _crop(rm, 100),
    "100 m offset": lambda rm: __import__("dataclasses").replace(rm, x=rm.x + 100.0),
    "another spacing": lambda rm: __import__("dataclasses").replace(rm, x=rm.x * 1.01,
                                                                     y=rm.y * 1.01),
    "other cells": lambda rm: __import__("dataclasses").replace(
        rm, cell_names=tuple(reversed(rm.cell_names))),
    "other hysteresis": lambda rm: __import__("dataclasses").replace(
        rm, metadata={**rm.metadata, "hysteresis_db": 1.0}),
    "written before the NR cap": lambda rm: __import__("dataclasses").replace(
        rm, metadata={k: v for k, v in rm.metadata.items() if k != "max_spectral_efficiency"}),
}


@pytest.mark.parametrize("case", list(TAMPER))
def test_stored_map_with_the_right_hash_but_other_content_is_rebuilt(tmp_path, case):
    """Issue #15 item 2: a stored map was used whenever its scenario_hash matched."""
    import numpy as np

    from camp_mujoco.radio.io import save_radio_map

    path = tmp_path / "hall.toml"
    path.write_text(BASE)
    scenario = load_scenario(path)
    good = scenario.build_radio_map()
    bad = TAMPER[case](good)
    assert bad.metadata["scenario_hash"] == scenario.hash
    assert scenario.stored_map_mismatch(bad) is not None
    save_radio_map(bad, scenario.radio_map_path)
    used = load_scenario(path).radio_map
    np.testing.assert_array_equal(used.x, good.x)
    np.testing.assert_array_equal(used.rsrp_dbm, good.rsrp_dbm)
    assert used.cell_names == good.cell_names and used.metadata == good.metadata


def test_matching_stored_map_is_used(tmp_path):
    from camp_mujoco.radio.io import save_radio_map

    path = tmp_path / "hall.toml"
    path.write_text(BASE)
    scenario = load_scenario(path)
    built = scenario.build_radio_map()
    marked = __import__("dataclasses").replace(built, metadata={**built.metadata, "note": "mine"})
    save_radio_map(marked, scenario.radio_map_path)
    assert load_scenario(path).radio_map.metadata["note"] == "mine"
