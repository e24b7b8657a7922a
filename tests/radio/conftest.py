"""Fixtures shared by the radio tests."""

from __future__ import annotations

import pytest
from radio_helpers import RACK, make_layout

from camp_mujoco.radio.config import BaseStation, RadioConfig
from camp_mujoco.world.layout import Layout


@pytest.fixture
def rack_layout() -> Layout:
    return make_layout(obstacles=(RACK,))


@pytest.fixture
def two_cells() -> list[BaseStation]:
    return [BaseStation("west", 1.0, 10.0, 3.0), BaseStation("east", 29.0, 10.0, 3.0)]


@pytest.fixture
def config() -> RadioConfig:
    return RadioConfig(model="InF-DL")
