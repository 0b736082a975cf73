"""Game profiles and reward sources, without a display."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from pixeldrive.actuation import KeyBindings

from pixeldrive.config import ConfigError
from pixeldrive.games import RewardConfig, games_dir, list_games, load_profile, validate_profile
from pixeldrive.reward import (
    ConstantRewardSource,
    EstimatorRewardSource,
    RewardSignal,
    RewardSource,
    make_reward_source,
)

MINIMAL = {"name": "mygame", "window": "My Game"}


def test_shipped_profiles_load_from_the_package() -> None:
    assert games_dir() == Path(str(resources.files("pixeldrive.configs").joinpath("games")))
    assert {"pixeldrive", "torcs"} <= set(list_games())
    builtin = load_profile("pixeldrive")
    assert (builtin.window, builtin.match, builtin.actuator) == ("pixeldrive", "exact", "xtest")
    assert builtin.launch is not None and builtin.launch.builtin
    assert [k.key for k in builtin.reset.keys] == ["Escape"]
    torcs = load_profile("torcs")
    assert [k.key for k in torcs.reset.keys] == ["Escape", "Return"]
    assert (torcs.keys.left, torcs.keys.right, torcs.keys.accel, torcs.keys.brake) == (
        "Left", "Right", "Up", "Down")
    assert torcs.launch is not None and torcs.launch.home == "private"
    assert torcs.period == pytest.approx(0.1)
    assert load_profile(games_dir() / "torcs.yaml") == torcs


@pytest.mark.parametrize(("extra", "field", "reason"), [
    ({"control_hz": 0}, "control_hz", "greater than 0"),
    ({"actuator": "joystick"}, "actuator", "'xtest'"),
    ({"keys": {"left": "Up"}}, "keys.left", "four keys must be different"),
    ({"keys": {"period": -1}}, "keys.period", "greater than 0"),
    ({"crop": "0,0,100"}, "crop", "expected 'x,y,w,h'"),
    ({"region": "0,0,10,10"}, "window", "exactly one"),
    ({"reset": {"keys": [{"hold": 0.1}]}}, "reset.keys.0.key", "Field required"),
    ({"reward": {"source": "magic"}}, "reward.source", "'constant' or 'estimator'"),
    ({"gamepad": {"steer_axis": "RX"}}, "gamepad.steer_axis", "only the vjoy actuator"),
    ({"launch": {"builtin": True, "command": ["x"]}}, "launch.builtin", "exactly one"),
    ({"contol_hz": 20}, "contol_hz", "unknown field"),
])
def test_bad_fields_are_named(extra: dict, field: str, reason: str) -> None:
    with pytest.raises(ConfigError) as err:
        validate_profile({**MINIMAL, **extra}, "games/mygame.yaml")
    assert err.value.source == "games/mygame.yaml"
    assert err.value.field == field
    assert reason in err.value.reason


def test_profiles_and_the_play_command_name_the_registered_actuators() -> None:
    import argparse

    from pixeldrive.actuation import BACKENDS, PROFILE_ACTUATORS

    from pixeldrive.cli import build_parser

    assert set(PROFILE_ACTUATORS) == set(BACKENDS) - {"recording"}
    for name in PROFILE_ACTUATORS:
        assert validate_profile({**MINIMAL, "actuator": name}).actuator == name
    with pytest.raises(ConfigError, match="actuator"):
        validate_profile({**MINIMAL, "actuator": "recording"})
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    option = next(a for a in sub.choices["play"]._actions if "--actuator" in a.option_strings)
    assert tuple(option.choices) == PROFILE_ACTUATORS


def test_files_that_are_not_profiles(tmp_path: Path) -> None:
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [unclosed\n")
    # the whole file, not a field of it: no "field `(syntax)`" in the message
    with pytest.raises(ConfigError, match=r"broken\.yaml: not valid YAML: .* at line 2") as info:
        load_profile(broken)
    assert info.value.field == "(syntax)"
    listing = tmp_path / "list.yaml"
    listing.write_text("- a\n- b\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_profile(listing)
    with pytest.raises(ConfigError, match="no such file"):
        load_profile(tmp_path / "absent.yaml")


def test_actuator_arguments_follow_the_profile() -> None:
    profile = validate_profile({**MINIMAL, "keys": {"left": "a", "right": "d", "accel": "w",
                                                    "brake": "s", "period": 0.2},
                                "max_steer_rate": None})
    kw = profile.actuator_kwargs("xtest", ":5")
    assert kw == {"max_steer_rate": None, "display": ":5", "period": 0.2,
                  "bindings": KeyBindings("a", "d", "w", "s")}
    vjoy = validate_profile({**MINIMAL, "actuator": "vjoy",
                             "gamepad": {"device_id": 2, "steer_axis": "RX"}})
    assert vjoy.actuator_kwargs("vjoy") == {"max_steer_rate": 8.0, "device_id": 2,
                                            "steer_axis": "RX", "accel_axis": "RZ",
                                            "brake_axis": "Z"}
    assert load_profile("pixeldrive").actuator_kwargs("uinput")["name"] == (
        "pixeldrive virtual gamepad")


def test_constant_reward_ends_on_a_still_picture() -> None:
    source = ConstantRewardSource(value=1.5, stuck_steps=3, threshold=0.5)
    assert isinstance(source, RewardSource)
    rng = np.random.default_rng(0)
    moving = [rng.integers(0, 255, (60, 80, 3), dtype=np.uint8) for _ in range(5)]
    assert not any(source(f).terminated for f in moving)
    still = moving[-1]
    signals = [source(still.copy()) for _ in range(3)]
    assert [s.terminated for s in signals] == [False, False, True]
    assert signals[-1].reason == "stuck" and signals[-1].reward == 1.5
    source.reset()
    assert not source(still).terminated, "reset forgets the still frames"
    # noise well under the threshold (a blinking cursor, compression) still counts as still
    nudged = still.copy()
    nudged[0, :4] ^= 1
    assert source(nudged).info["picture_change"] < 0.5


@dataclass
class FakeEstimate:
    speed: float
    track_pos: float
    angle: float
    confidence: float
    reward: float
    off_road: bool
    stuck: bool


class FakeEstimator:
    def __init__(self, script: list[FakeEstimate], **options: object) -> None:
        self.script, self.options, self.resets = list(script), options, 0

    def reset(self) -> None:
        self.resets += 1

    def update(self, frame: np.ndarray) -> FakeEstimate:
        return self.script.pop(0)


def test_estimator_reward_source(monkeypatch: pytest.MonkeyPatch) -> None:
    import pixeldrive.reward.sources as sources

    est = [FakeEstimate(10, 0, 0, 0.9, 1.0, False, False),
           FakeEstimate(9, 1.1, 0, 0.8, 0.5, True, False),
           FakeEstimate(8, 1.2, 0, 0.8, 0.2, True, False)]
    monkeypatch.setattr(sources, "RewardEstimator", lambda **kw: FakeEstimator(est, **kw))
    source = make_reward_source(RewardConfig(source="estimator", offroad_grace=1,
                                             offroad_penalty=5.0, options={"camera": "chase"}))
    assert isinstance(source, EstimatorRewardSource)
    assert source.estimator.options == {"camera": "chase"}
    source.reset()
    frame = np.zeros((48, 64, 3), np.uint8)
    first, second, third = source(frame), source(frame), source(frame)
    assert first == RewardSignal(1.0, False, None, first.info) and first.info["speed"] == 10
    assert not second.terminated, "one step off the road is within the grace"
    assert third == RewardSignal(-5.0, True, "off_track", third.info)


def test_a_profile_extends_another_and_states_only_what_differs(tmp_path) -> None:
    from pixeldrive.games import load_profile
    from pixeldrive.validation import ConfigError

    variant = tmp_path / "mine.yaml"
    variant.write_text("extends: torcs\nname: mine\ncontrol_hz: 20\nlaunch:\n  vars: {camera: 0}\n")
    base, mine = load_profile("torcs"), load_profile(variant)
    assert (mine.name, mine.control_hz) == ("mine", 20)
    # mappings merge key by key: the other launch variables and fields stay the base's
    assert mine.launch.vars == {**base.launch.vars, "camera": 0}
    assert mine.launch.edits == base.launch.edits and mine.keys == base.keys
    chase = load_profile("torcs-chase")
    assert chase.launch.vars["camera"] == 0 and chase.reward.surface is not None
    assert base.reward.surface is None  # the bumper view has no detector fitted for it
    loop = tmp_path / "loop.yaml"
    loop.write_text("extends: loop.yaml\nname: loop\n")
    with pytest.raises(ConfigError, match="extends itself"):
        load_profile(loop)
