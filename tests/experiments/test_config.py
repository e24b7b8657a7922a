"""Run configurations: strict keys, validated values, dotted overrides, shipped defaults."""

import json

import pytest

from camp_mujoco.experiments.config import ConfigError, config_from_dict, list_configs, load_config


def _write(tmp_path, text, name="run.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_configs_load_and_resolve_dim():
    assert {"oda", "grid", "svq", "som"} <= set(list_configs())
    for name in ("oda", "grid", "svq", "som"):
        cfg = load_config(name)
        assert cfg.env.scenario == "thesis"
        assert cfg.env.id == "camp_mujoco/CampNav-v0"
        json.dumps(cfg.to_dict())  # JSON-able
    assert load_config("oda").quantizer.params["dim"] == 2
    assert load_config("oda").quantizer.params["K_max"] <= 150


@pytest.mark.parametrize("text, field", [
    ("[training]\nepisodez = 5\n", "training.episodez"),
    ("[trainig]\nepisodes = 5\n", "trainig"),
    ("[env]\nscenaro = 'thesis'\n", "env.scenaro"),
    ("[env.kwargs]\nobserve_radioo = true\n", "env.kwargs.observe_radioo"),
    ("[quantizer]\nname = 'oda'\n[quantizer.params]\nKmax = 5\n", "quantizer.params.Kmax"),
    ("[agent]\nalpah = 0.5\n", "agent.alpah"),
    ("[agent]\nseed = 3\n", "agent.seed"),
])
def test_unknown_key_names_file_field_and_value(tmp_path, text, field):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    msg = str(err.value)
    assert str(path) in msg and field in msg
    assert err.value.field == field
    assert isinstance(err.value, ValueError)


@pytest.mark.parametrize("text, field", [
    ("[training]\nepisodes = 0\n", "training.episodes"),
    ("[training]\nepisodes = 'many'\n", "training.episodes"),
    ("[training]\nseed = true\n", "training.seed"),
    ("[env]\nstep_length = -1.0\n", "env.step_length"),
    ("[env]\nreward_weights = [1.0, 1.0]\n", "env.reward_weights"),
    ("[env]\nid = 'CartPole-v1'\n", "env.id"),
    ("[env]\nscenario = 'no_such_scenario'\n", "env.scenario"),
    ("[quantizer]\nname = 'kmeans'\n", "quantizer.name"),
    ("[quantizer]\nname = 'oda'\n[quantizer.params]\nT_min = 10.0\nT_max = 1.0\n", "quantizer.params"),
    ("[agent]\nalpha = 2.0\n", "agent"),
])
def test_bad_values_are_config_errors(tmp_path, text, field):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.field == field
    assert str(path) in str(err.value)


def test_not_toml_is_a_config_error(tmp_path):
    path = _write(tmp_path, "[training\nepisodes = 3\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(path)
    with pytest.raises(ConfigError, match="no shipped config"):
        load_config("no_such_config")


def test_overrides_apply_and_are_validated():
    cfg = load_config("grid", ["training.episodes=7", "quantizer.params.bins=[5, 4]",
                               "env.scenario=open_hall", "agent.alpha=0.25"])
    assert cfg.training.episodes == 7
    assert cfg.quantizer.params["bins"] == [5, 4]
    assert cfg.env.scenario == "open_hall"
    assert cfg.agent["alpha"] == 0.25
    assert cfg.overrides[0] == "training.episodes=7"
    cfg.make_agent  # noqa: B018
    with pytest.raises(ConfigError) as err:
        load_config("oda", ["training.episodez=50"])
    assert "--set training.episodez=50" in str(err.value) and err.value.field == "training.episodez"
    with pytest.raises(ConfigError) as err:
        load_config("oda", ["training.episodes=-3"])
    assert err.value.field == "training.episodes" and err.value.value == -3
    with pytest.raises(ConfigError, match="unknown section"):
        load_config("oda", ["train.episodes=3"])
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        load_config("oda", ["training.episodes"])


def test_minimal_config_takes_defaults_and_round_trips():
    cfg = config_from_dict({})
    again = config_from_dict(cfg.to_dict())
    assert again.to_dict() == cfg.to_dict()


@pytest.mark.parametrize("env_id", ["camp_mujoco/CampNav-v0", "camp_mujoco/CampNavMujoco-v0"])
def test_env_kwargs_are_checked_against_the_env_class(tmp_path, env_id):
    """The registry's entry point is a creator (`make_camp_nav`); the keys are those of the
    class it makes: the sensing options and the observation flags are accepted."""
    path = _write(tmp_path, f"[env]\nid = '{env_id}'\n[env.kwargs]\nobserve_heading = true\n"
                            "observe_scan = true\naction_mask = true\nmask_margin = 0.1\n"
                            "[env.kwargs.lidar]\nbeams = 8\n")
    cfg = load_config(path)
    assert cfg.env.kwargs["observe_scan"] is True
    assert cfg.quantizer.params["dim"] == 2 + 1 + 8
    with pytest.raises(ConfigError, match="observe_scan"):
        load_config(_write(tmp_path, f"[env]\nid = '{env_id}'\n[env.kwargs]\n"
                                     "observe_scan = 1\n", "bad.toml"))
