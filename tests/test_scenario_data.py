"""The committed radio maps are exactly what their TOML files produce."""

from pathlib import Path

import numpy as np
import pytest

from camp_mujoco.radio.io import load_radio_map
from camp_mujoco.scenario import list_scenarios, load_scenario

ARRAYS = ("x", "y", "rsrp_dbm", "los", "serving_cell", "handover_region",
          "handover_probability", "sinr_db", "throughput_mbps")


BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
#: Layouts held out from every tuning run (benchmarks/heldout/README.md): not shipped
HELDOUT = sorted((BENCHMARKS / "heldout").glob("*.toml"))
#: The second held-out set (benchmarks/heldout_2/README.md), written after the first was seen
HELDOUT_2 = sorted((BENCHMARKS / "heldout_2").glob("*.toml"))
#: The third held-out set (benchmarks/heldout_3/README.md), written after the second was seen
HELDOUT_3 = sorted((BENCHMARKS / "heldout_3").glob("*.toml"))
#: Layouts for tuning exploration on detours (benchmarks/tuning_layouts/README.md)
TUNING_LAYOUTS = sorted((BENCHMARKS / "tuning_layouts").glob("*.toml"))


@pytest.mark.parametrize("name", list_scenarios() + [str(p) for p in HELDOUT + HELDOUT_2 + HELDOUT_3
                                                       + TUNING_LAYOUTS])
def test_committed_radio_map_regenerates_bit_for_bit(name):
    scenario = load_scenario(name)
    stored = load_radio_map(scenario.radio_map_path)
    rebuilt = scenario.build_radio_map()
    assert stored.metadata["scenario_hash"] == scenario.hash
    assert stored.cell_names == tuple(s.name for s in scenario.base_stations)
    for field in ARRAYS:
        a, b = getattr(stored, field), getattr(rebuilt, field)
        assert a.dtype == b.dtype and a.shape == b.shape, field
        assert np.array_equal(a, b), f"{name}: {field} differs from a fresh build"


def test_stale_map_is_rebuilt_not_used(tmp_path):
    src = load_scenario("open_hall")
    text = src.path.read_text().replace("seed = 11", "seed = 12")
    edited = tmp_path / "open_hall.toml"
    edited.write_text(text)
    # a map built from the old file sits beside the edited one
    (tmp_path / "open_hall.radio.npz").write_bytes(src.radio_map_path.read_bytes())
    scenario = load_scenario(edited)
    assert scenario.hash != src.hash
    assert scenario.radio_map.metadata["scenario_hash"] == scenario.hash
    assert not np.array_equal(scenario.radio_map.rsrp_dbm, src.radio_map.rsrp_dbm)


def test_radio_maps_are_plausible():
    for name in list_scenarios():
        m = load_scenario(name).radio_map
        assert m.rsrp_dbm.min() > -140 and m.rsrp_dbm.max() < -40, name
        assert 0 < m.handover_region.mean() < 0.5, name
    dead = load_scenario("dead_zone").radio_map.summary()
    assert dead["share_below_minus100_dbm"] > 0.1  # the dead zone exists


def _table_label(density: float, antennas_above: bool) -> str:
    """TR 38.901 Table 7.2-4: dense at r >= 40 %, high when the antennas are above the clutter."""
    return f"InF-{'D' if density >= 0.4 else 'S'}{'H' if antennas_above else 'L'}"


def test_model_label_document_matches_the_scenario_files():
    """Issue #15 item 21: docs/scenario_models.md states every scenario's clutter density,
    antenna and rack heights and the label Table 7.2-4 implies; recomputed here."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "scenario_models.md").read_text()
    rows = {line.split("|")[1].strip().strip("`"): [c.strip() for c in line.split("|")[2:-1]]
            for line in doc.splitlines() if line.startswith("| `")}
    assert sorted(rows) == list_scenarios()
    for name, (label, density, heights, implied) in rows.items():
        s = load_scenario(name)
        layout = s.layout
        r = sum((b.xmax - b.xmin) * (b.ymax - b.ymin) for b in layout.obstacles) / (
            layout.width * layout.depth)
        bs = max(b.height for b in s.base_stations)
        rack = max(b.height for b in layout.obstacles)
        assert label == s.radio_config.model, name
        assert density == f"{100 * r:.1f} %", name
        assert heights.startswith(f"{bs:.1f} m") and heights.endswith(f"{rack:.1f} m"), name
        assert implied == _table_label(r, bs > rack), name


def test_heldout_and_tuning_layouts_are_valid_and_not_shipped():
    assert [p.stem for p in HELDOUT] == ["cross_dock", "pillar_yard", "s_route"]
    assert [p.stem for p in HELDOUT_2] == ["comb_aisles", "ring_block", "slalom_pallets"]
    assert [p.stem for p in HELDOUT_3] == ["herringbone", "l_corner", "two_doors"]
    assert [p.stem for p in TUNING_LAYOUTS] == ["back_door", "detour_u"]
    for path in HELDOUT + HELDOUT_2 + HELDOUT_3 + TUNING_LAYOUTS:
        scenario = load_scenario(path)
        assert scenario.name == path.stem and scenario.name not in list_scenarios()
        assert scenario.radio_map.metadata["scenario_hash"] == scenario.hash
