"""Configs: every preset loads; every error is a `ConfigError` naming the file and the field;
no malformed config gets past validation with anything but a `ConfigError`."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from training_testlib import tiny_config

from pixeldrive.config import (
    CONTINUOUS_ALGORITHMS,
    DISCRETE_ALGORITHMS,
    PRESETS,
    ConfigError,
    TrainConfig,
    load_config,
    preset_path,
    validate_config,
)


def preset_dict(name: str) -> dict[str, Any]:
    return yaml.safe_load(preset_path(name).read_text())


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_loads(name: str) -> None:
    cfg = load_config(name)
    assert isinstance(cfg, TrainConfig)
    assert cfg.algorithm == preset_dict(name)["algorithm"]
    if cfg.discrete:
        assert cfg.critic is None and cfg.strategy.method == "epsilon_greedy"
        assert cfg.env.discrete.n_actions == 1053
    else:
        assert cfg.critic is not None and cfg.strategy.method != "epsilon_greedy"
    assert cfg.network.dueling == (cfg.algorithm == "d3qn")


def test_a_preset_loads_the_same_by_name_and_by_path() -> None:
    assert load_config("td3") == load_config(preset_path("td3"))


def test_overrides_reach_nested_fields() -> None:
    cfg = load_config("dqn", {"replay_memory.memory_size": 5000, "env.track_seeds": "oval"})
    assert cfg.replay_memory.memory_size == 5000 and cfg.env.track_seeds == "oval"


# (preset, overrides, the field the error must name)
BAD_OVERRIDES = [
    ("dqn", {"learning_rat": 0.1}, "learning_rat"),
    ("dqn", {"env.camra": "chase"}, "env.camra"),
    ("dqn", {"num_episodes": "many"}, "num_episodes"),
    ("dqn", {"discount_factor": [0.9]}, "discount_factor"),
    ("dqn", {"env.discrete": 5}, "env.discrete"),
    ("dqn", {"seed": 1.5}, "seed"),
    ("dqn", {"discount_factor": 1.5}, "discount_factor"),
    ("dqn", {"replay_memory.memory_size": 0}, "replay_memory.memory_size"),
    ("dqn", {"env.source": "atari"}, "env.source"),
    ("ddpg", {"critic": None}, "critic"),
    ("td3", {"critic": None}, "critic"),
    ("ddpg", {"strategy.method": "epsilon_greedy"}, "strategy.method"),
    ("td3", {"optimizer": {"learning_rate": 0.001}}, "optimizer"),
    ("dqn", {"strategy.method": "ornstein_uhlenbeck"}, "strategy.method"),
    ("ddqn", {"strategy.method": "gaussian"}, "strategy.method"),
    ("dqn", {"critic": {"hidden": 64}}, "critic"),
    ("d3qn", {"network.dueling": False}, "network.dueling"),
    ("dqn", {"env.size": 48}, "env.size"),
    ("ddpg", {"env.size": 32}, "env.size"),
    ("dqn", {"replay_memory.sample_size": 200, "replay_memory.memory_size": 100},
     "replay_memory.sample_size"),
    ("ddpg-state", {"replay_memory.random_shift": 4}, "replay_memory.random_shift"),
    ("ddpg-state", {"replay_memory.random_flip": True}, "replay_memory.random_flip"),
    ("ddpg", {"strategy.random_brake": 0.1, "strategy.random_start": False},
     "strategy.random_brake"),
    ("td3", {"strategy.random_brake": 0.1, "strategy.random_start": False}, "strategy.random_brake"),
    ("dqn", {"strategy.random_start": True}, "strategy.random_start"),
    ("d3qn", {"saturation_penalty": 1.0}, "saturation_penalty"),
    ("td3", {"saturation_penalty": -1.0}, "saturation_penalty"),
    ("d3qn", {"strategy.random_brake": 0.1, "env.discrete.brake": 1}, "strategy.random_brake"),
    ("d3qn", {"strategy.random_brake": 1.2}, "strategy.random_brake"),
    ("ddpg", {"strategy.random_hold": 2.0}, "strategy.random_hold"),
    ("d3qn", {"strategy.random_hold": 1.0}, "strategy.random_hold"),
    ("td3", {"env.grid_share": 0.2, "env.start": "grid"}, "env.grid_share"),
    ("d3qn", {"strategy.brake_pulse": 0.01}, "strategy.brake_pulse"),
    ("td3", {"strategy.brake_pulse": 0.0}, "strategy.brake_pulse"),
    ("td3", {"strategy.brake_pulse": 0.01, "strategy.brake_pulse_steps": 0},
     "strategy.brake_pulse_steps"),
    ("td3", {"env.grid_share": 1.5}, "env.grid_share"),
    ("dqn", {"env.track_seeds": "9-3"}, "env.track_seeds"),
    ("dqn", {"env.eval_track_seeds": "10-x"}, "env.eval_track_seeds"),
    ("dqn", {"env.track_seeds": ""}, "env.track_seeds"),
    ("dqn", {"env.track_seeds": "nowhere"}, "env.track_seeds"),
    ("dqn", {"env.track_seeds": [1, "a"]}, "env.track_seeds"),
    ("dqn", {"strategy.min_epsilon": 0.5, "strategy.epsilon": 0.1}, "strategy"),
]


@pytest.mark.parametrize(("preset", "overrides", "field"), BAD_OVERRIDES,
                         ids=[f"{p}-{'-'.join(o)}" for p, o, _ in BAD_OVERRIDES])
def test_errors_name_the_field_and_the_file(preset: str, overrides: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(preset, overrides)
    err = info.value
    # the file, and the override that broke it: the value came from the command line
    assert err.source.startswith(f"{preset_path(preset)} with the override "), err.source
    assert any(f"{key}={value!r}" in err.source for key, value in overrides.items()), err.source
    # a union's branch may follow the field's name (`env.track_seeds.int`)
    assert err.field == field or err.field.startswith(field + "."), str(err)
    assert str(preset_path(preset)) in str(err) and f"`{err.field}`" in str(err)
    assert err.reason and err.reason in str(err)


def test_state_observations_only_exist_in_the_sim() -> None:
    data = tiny_config("ddpg", **{"env.obs_type": "state"})
    with pytest.raises(ConfigError) as info:
        validate_config(data, "x.yaml")
    assert info.value.field == "env.obs_type"


def test_discrete_and_continuous_sections_do_not_mix() -> None:
    for algorithm in DISCRETE_ALGORITHMS:
        data = tiny_config(algorithm, actor_optimizer={"learning_rate": 0.001})
        with pytest.raises(ConfigError, match="actor_optimizer"):
            validate_config(data)
    for algorithm in CONTINUOUS_ALGORITHMS:
        data = tiny_config(algorithm, **{"network.dueling": True})
        with pytest.raises(ConfigError, match="network.dueling"):
            validate_config(data)


def test_malformed_yaml_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("algorithm: dqn\nenv: [unclosed\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.field == "(syntax)" and str(path) in str(info.value)


def test_a_yaml_list_is_not_a_config(tmp_path: Path) -> None:
    path = tmp_path / "list.yaml"
    path.write_text("- algorithm\n- dqn\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.field == "(top level)" and str(path) in str(info.value)


def test_an_empty_file_misses_the_algorithm(tmp_path: Path) -> None:
    path = tmp_path / "empty.yaml"
    path.write_text("")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.field == "algorithm" and str(path) in str(info.value)


def test_a_missing_file_and_an_unknown_preset(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError) as info:
        load_config(missing)
    assert info.value.field == "(file)" and str(missing) in str(info.value)
    with pytest.raises(ConfigError) as info:
        load_config("d4qn")
    assert info.value.field == "(name)" and "d4qn" in str(info.value)
    for name in PRESETS:
        assert name in str(info.value)


# -- property-based: malformed configs never get anything but a ConfigError ---------------

ODD_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.lists(st.integers(-5, 5), max_size=4), st.lists(st.text(max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(-3, 3), max_size=3),
    st.sampled_from(["0-49", "oval", "1,5,9", "5-", "-", "sim", "gym:", "1e3", "linear",
                     "adam", "epsilon_greedy", "gaussian", "ornstein_uhlenbeck", "dqn", "td3"]),
)


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for key, value in data.items():
            out.extend(_paths(value, (*prefix, key)))
    return out


def _mutate(data: dict, draw) -> dict:
    data = copy.deepcopy(data)
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        key = path[-1]
        op = draw(st.sampled_from(["delete", "rename", "replace", "scale", "add"]))
        if op == "delete":
            del parent[key]
        elif op == "rename":
            parent[str(key) + draw(st.sampled_from(["_", "s", "X"]))] = parent.pop(key)
        elif op == "replace":
            parent[key] = draw(ODD_VALUES)
        elif op == "scale" and isinstance(parent[key], int | float) \
                and not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(st.sampled_from([-1, 0, 1000, 1e9, -0.5]))
        elif op == "add":
            parent[draw(st.text(min_size=1, max_size=6))] = draw(ODD_VALUES)
    return data


@st.composite
def mutated_configs(draw) -> tuple[str, dict]:
    name = draw(st.sampled_from(PRESETS))
    return name, _mutate(preset_dict(name), draw)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_configs())
def test_mutated_presets_raise_only_config_errors(case: tuple[str, dict]) -> None:
    name, data = case
    try:
        cfg = validate_config(data, f"{name}.yaml")
    except ConfigError as err:
        assert err.source == f"{name}.yaml" and err.field and err.reason
        assert str(err).startswith(f"{name}.yaml: field `")
    else:
        assert isinstance(cfg, TrainConfig)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(case=mutated_configs(), cut=st.integers(0, 10_000),
       junk=st.text(alphabet=":-[]{}#&*!|>'\"%@` \n\t", max_size=4))
def test_corrupted_yaml_files_raise_only_config_errors(tmp_path: Path, case: tuple[str, dict],
                                                       cut: int, junk: str) -> None:
    name, data = case
    text = yaml.safe_dump(data, sort_keys=False)
    cut %= len(text) + 1
    path = tmp_path / f"{name}-mutated.yaml"
    path.write_text(text[:cut] + junk + text[cut:])
    try:
        load_config(path)
    except ConfigError as err:
        assert err.source == str(path) and str(path) in str(err)


@pytest.mark.parametrize("override,field", [
    ({"env.track_seeds": True}, "env.track_seeds"),
    ({"env.track_seeds": "0-10000000000"}, "env.track_seeds"),
    ({"strategy.epsilon": 2.0}, "strategy.epsilon"),
])
def test_values_that_would_fail_later_are_refused_up_front(override, field):
    with pytest.raises(ConfigError) as exc:
        load_config("dqn", override)
    assert exc.value.field == field


def test_ou_parameters_are_checked_where_they_are_written():
    with pytest.raises(ConfigError) as exc:
        load_config("ddpg-state", {"strategy.method": "ornstein_uhlenbeck",
                                   "strategy.theta": [3.0, 1.0, 1.0]})
    assert exc.value.field == "strategy.theta"
    with pytest.raises(ConfigError) as exc:
        load_config("ddpg-state", {"strategy.method": "ornstein_uhlenbeck",
                                   "strategy.sigma": -0.1})
    assert exc.value.field == "strategy.sigma"


def test_a_config_that_is_not_utf8_is_a_config_error(tmp_path):
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("algorithm: dqn # caf\xe9\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="UTF-8"):
        load_config(bad)


def test_estimated_reward_hides_the_sims_reward_in_training_only():
    from pixeldrive.envs.factory import make_env
    from pixeldrive.reward import EstimatedReward

    cfg = load_config("td3", {"env.reward": "estimated", "env.track_seeds": "oval"})
    train_env = make_env(cfg.env, False, 50)
    assert isinstance(train_env, EstimatedReward)
    train_env.reset(seed=0)
    _, reward, _, _, info = train_env.step([0.0, 1.0, 0.0])
    assert "true_reward" in info and reward == info["estimated"].reward
    eval_env = make_env(cfg.env, False, 50, evaluation=True)
    assert not isinstance(eval_env, EstimatedReward)
    with pytest.raises(ConfigError) as exc:
        load_config("dqn", {"env.reward": "estimated", "env.source": "gym:CarRacing-v3"})
    assert exc.value.field == "env.reward"


def test_episode_end_penalties_apply_in_training_and_not_in_evaluation():
    from pixeldrive.envs.factory import make_env

    cfg = load_config("td3", {"env.track_seeds": "oval", "env.eval_track_seeds": "oval",
                              "env.stuck_steps": 3, "env.stuck_penalty": 45.0,
                              "env.obs_type": "state"})

    def stuck_reward(env) -> tuple[float, str]:
        env.reset(seed=0)
        for _ in range(10):
            _, reward, term, _, info = env.step([0.0, 0.0, 1.0])
            if term:
                return reward, info["termination"]
        raise AssertionError("a braking car never got stuck")

    assert stuck_reward(make_env(cfg.env, False, 50)) == (-45.0, "stuck")
    assert stuck_reward(make_env(cfg.env, False, 50, evaluation=True)) == (-20.0, "stuck")


def test_a_grid_share_applies_in_training_and_not_in_evaluation():
    from pixeldrive.envs.factory import make_env

    cfg = load_config("td3", {"env.track_seeds": "oval", "env.eval_track_seeds": "oval",
                              "env.grid_share": 1.0, "env.start_speed": 8.0,
                              "env.obs_type": "state"})
    train, held_out = make_env(cfg.env, False, 50), make_env(cfg.env, False, 50, evaluation=True)
    assert (train.unwrapped.start, train.unwrapped.grid_share) == ("random", 1.0)
    assert (held_out.unwrapped.start, held_out.unwrapped.grid_share) == ("grid", 0.0)
    train.reset(seed=0)
    car = train.unwrapped.sim.car
    assert (train.unwrapped.sim.start_s, car.speed) == (0.0, 0.0)  # on the line, from rest
