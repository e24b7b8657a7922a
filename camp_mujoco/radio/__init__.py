"""Radio model of the warehouse: 3GPP path loss, correlated shadowing, RSRP maps, A3 handover
regions, SINR / throughput, radio-map I/O and import of measured maps.

Public API::

    RadioMap.build(layout, base_stations, config, seed, scenario_hash="") -> RadioMap
    path_loss_db(model, d3d_m, fc_ghz, los) -> ndarray
    save_radio_map(radio_map, path); load_radio_map(path) -> RadioMap
    import_measurements_csv(path, layout, cell_names, ...) -> RadioMap
    A3HandoverTracker(hysteresis_db, offset_db, time_to_trigger_s, n_cells)
"""

from camp_mujoco.radio.config import PATH_LOSS_MODELS, BaseStation, RadioConfig
from camp_mujoco.radio.derived import a3_margin_db, derive_maps
from camp_mujoco.radio.errors import CsvError, PathLossRangeError, RadioMapError
from camp_mujoco.radio.handover import A3HandoverTracker
from camp_mujoco.radio.io import (
    SCHEMA_VERSION,
    import_measurements_csv,
    load_radio_map,
    save_radio_map,
)
from camp_mujoco.radio.pathloss import (
    FREQUENCY_RANGE_GHZ,
    decorrelation_distance_m,
    distance_range_m,
    path_loss_db,
    path_loss_los_db,
    path_loss_nlos_db,
    shadow_fading_sigma_db,
)
from camp_mujoco.radio.radiomap import SAMPLED_MAPS, RadioMap
from camp_mujoco.radio.shadowing import correlated_field, field_generator

__all__ = [
    "PATH_LOSS_MODELS", "BaseStation", "RadioConfig",
    "a3_margin_db", "derive_maps",
    "CsvError", "PathLossRangeError", "RadioMapError",
    "A3HandoverTracker",
    "SCHEMA_VERSION", "import_measurements_csv", "load_radio_map", "save_radio_map",
    "FREQUENCY_RANGE_GHZ", "decorrelation_distance_m", "distance_range_m", "path_loss_db",
    "path_loss_los_db", "path_loss_nlos_db", "shadow_fading_sigma_db",
    "SAMPLED_MAPS", "RadioMap",
    "correlated_field", "field_generator",
]
