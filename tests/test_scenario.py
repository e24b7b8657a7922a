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
