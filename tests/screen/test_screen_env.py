"""`pixeldrive/Screen-v0` on a sim window: spaces, real-time stepping, endings and errors."""

from __future__ import annotations

import sys
import time

import gymnasium as gym
import numpy as np
import pytest
from pixeldrive.actuation import BackendUnavailableError, RecordingActuator
from pixeldrive.capture import NoDisplayError, RegionOutsideScreenError, WindowNotFoundError
from screen_testlib import SimWindowProcess, XConnection, restart

import pixeldrive  # noqa: F401 - registers the envs
from pixeldrive.config import ConfigError
from pixeldrive.envs.previous_action import PreviousAction
from pixeldrive.envs.screen import ScreenEnv
from pixeldrive.games import RewardConfig, load_profile
from pixeldrive.reward import RewardSignal

ACCEL = np.array([0.0, 1.0, 0.0], np.float32)
NEUTRAL = np.zeros(3, np.float32)


@pytest.fixture
def make_env(sim_window: SimWindowProcess):
    made = []

    def make(**kwargs):
        kwargs.setdefault("title", sim_window.title)
        env = gym.make("pixeldrive/Screen-v0", **kwargs)
        made.append(env)
        return env

    yield make
    for env in made:
        env.close()


def test_spaces_are_race_v0s_and_the_car_really_drives(sim_window, make_env) -> None:
    race = gym.make("pixeldrive/Race-v0")
    env = make_env()
    assert env.observation_space == race.observation_space
    assert env.action_space == race.action_space
    obs, info = env.reset()
    start = sim_window.wait_for(lambda r: r["speed"] == 0.0)
    assert start["resets"] >= 1, "reset presses the profile's reset key"
    assert obs.shape == (4, 128, 128) and obs.dtype == np.uint8 and obs in env.observation_space
    assert np.array_equal(obs[0], obs[3]), "the first stack repeats the first frame"
    for _ in range(12):
        obs, reward, terminated, truncated, info = env.step(ACCEL)
    assert not (terminated or truncated)
    assert obs in env.observation_space
    assert np.abs(obs[3].astype(int) - obs[2]).mean() > 0.5, "frames change while driving"
    assert sim_window.last()["speed"] > 5.0
    np.testing.assert_allclose(info["action_in_flight"], ACCEL)
    env.reset()
    assert sim_window.wait_for(lambda r: r["speed"] == 0.0)["distance"] == 0.0


def test_steps_keep_the_control_rate_and_report_overruns(make_env) -> None:
    # a tolerance of 0.8 periods leaves room for the time between one step's end and the
    # next call (capture, preprocessing, the test itself), so only the lateness the test
    # adds decides
    env = make_env(control_hz=20, overrun_tolerance=0.8)
    env.reset()
    stamps = []
    for _ in range(30):
        _, _, _, _, info = env.step(NEUTRAL)
        stamps.append(info["frame_time"])
    # a busy machine may make a step late now and then; the schedule must still hold
    assert info["overruns"] <= 2
    assert info["achieved_hz"] == pytest.approx(20.0, rel=0.1)
    assert np.median(np.diff(stamps)) == pytest.approx(0.05, rel=0.05)

    # A policy that thinks for a fifth of a period: the step absorbs it, the schedule holds.
    time.sleep(0.01)
    _, _, _, _, info = env.step(NEUTRAL)
    assert not info["overrun"] and 9 < info["late_ms"] < 40
    assert info["frame_time"] - stamps[-1] == pytest.approx(0.05, abs=0.01)
    before = info["overruns"]

    # 1.5 periods late is an overrun: counted, reported, and the step gets its full length.
    late_frame = info["frame_time"]
    time.sleep(0.075)
    _, _, _, _, info = env.step(NEUTRAL)
    assert info["overrun"] and info["overruns"] == before + 1 and info["late_ms"] > 70
    assert info["frame_time"] - late_frame == pytest.approx(0.125, abs=0.02)
    assert 48 < info["step_ms"] < 65


def test_window_killed_mid_episode_ends_it_with_the_keys_released(open_window,
                                                                  sim_window) -> None:
    window = open_window("--size", "200x150")
    env = gym.make("pixeldrive/Screen-v0", title=window.title)
    try:
        env.reset()
        for _ in range(3):
            env.step(ACCEL)
        with XConnection(window.display) as conn:
            assert conn.keys_down() == {"Up"}
            window.kill()
            _, reward, terminated, truncated, info = env.step(ACCEL)
            assert truncated and not terminated and reward == 0.0
            assert info["termination"] == "window_closed"
            assert window.title in info["error"] and "closed" in info["error"]
            assert env.unwrapped.actuator.last_applied.is_neutral
            assert conn.keys_down() == set()
        with pytest.raises(WindowNotFoundError, match="Windows that exist") as err:
            env.reset()
        assert repr(sim_window.title) in str(err.value)
        # the game started again under the same title: the next reset finds it
        again = SimWindowProcess(window.display, window.title, window.log.with_name("again"))
        try:
            obs, info = env.reset()
            assert obs in env.observation_space and info["region"] == "0,0,640,480"
            env.step(ACCEL)
            assert again.wait_for(lambda r: "accel" in r["keys"])
        finally:
            again.close()
    finally:
        env.close()
    assert env.unwrapped.actuator.closed


def test_missing_window_error_lists_the_windows(sim_window) -> None:
    with pytest.raises(WindowNotFoundError) as err:
        gym.make("pixeldrive/Screen-v0", title="no such game")
    message = str(err.value)
    assert "'no such game'" in message and repr(sim_window.title) in message
    assert "pixeldrive window" in message, "the profile's hint on starting the game"


def test_bad_profile_names_the_file_and_field(tmp_path, sim_window) -> None:
    bad = tmp_path / "mygame.yaml"
    bad.write_text("name: mygame\nwindow: some game\ncontrol_hz: fast\n")
    with pytest.raises(ConfigError, match=r"mygame\.yaml: field `control_hz`"):
        gym.make("pixeldrive/Screen-v0", game=str(bad))
    bad.write_text("name: mygame\nwindow: some game\nkeys: {left: Left, rihgt: Right}\n")
    with pytest.raises(ConfigError, match=r"field `keys.rihgt`: unknown field"):
        gym.make("pixeldrive/Screen-v0", game=str(bad))
    with pytest.raises(ConfigError, match="not a file and not a shipped game; games: "
                       "pixeldrive, torcs"):
        gym.make("pixeldrive/Screen-v0", game="no-such-game")


def test_region_outside_the_screen_and_missing_display_are_clear(sim_window) -> None:
    profile = load_profile("pixeldrive").model_copy(update={"window": None,
                                                            "region": "900,700,200,100"})
    with pytest.raises(RegionOutsideScreenError, match="outside"):
        ScreenEnv(profile)
    with pytest.raises(NoDisplayError, match=":9876"):
        ScreenEnv(title=sim_window.title, display=":9876")


def test_missing_backend_names_the_extra(sim_window, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "vgamepad", None)  # as on a machine without the extra
    with pytest.raises(BackendUnavailableError, match=r"pixeldrive\[windows\]"):
        ScreenEnv(title=sim_window.title, actuator="vgamepad")
    with pytest.raises(ValueError, match="unknown actuator 'joystick'; valid names: xtest"):
        ScreenEnv(title=sim_window.title, actuator="joystick")


def test_pluggable_reward_ends_episodes_and_stuck_is_the_default(sim_window) -> None:
    calls = []

    def reward(frame: np.ndarray) -> RewardSignal | float:
        calls.append(frame.shape)
        return RewardSignal(2.0, True, "finish") if len(calls) == 4 else 0.5

    with ScreenEnv(title=sim_window.title, reward=reward, control_hz=20) as env:
        env.reset()
        results = [env.step(NEUTRAL) for _ in range(3)]
    # the reset frame too, so a source that compares frames has a first one
    assert calls == [(240, 320, 3)] * 4, "the source sees the captured frame itself"
    assert [r[1] for r in results] == [0.5, 0.5, 2.0]
    assert results[-1][2] and results[-1][4]["termination"] == "finish"

    stuck = load_profile("pixeldrive").model_copy(update={"reward": RewardConfig(stuck_steps=4)})
    with ScreenEnv(stuck, title=sim_window.title, control_hz=20) as env:
        env.reset()
        ends = [env.step(NEUTRAL)[2] for _ in range(4)]
        assert ends == [False, False, False, True]
        info = env.step(NEUTRAL)[4]
    assert info["termination"] == "stuck" and info["reward_info"]["still_steps"] == 5


def test_given_actuator_and_previous_action_wrapper(sim_window) -> None:
    actuator = RecordingActuator(max_steer_rate=None)
    env = PreviousAction(ScreenEnv(title=sim_window.title, actuator=actuator, control_hz=20,
                                   max_steps=2))
    obs, _ = env.reset()
    assert set(obs) == {"frames", "action"} and not obs["action"].any()
    obs, _, _, truncated, info = env.step(np.array([-0.5, 0.25, 0.0], np.float32))
    np.testing.assert_allclose(obs["action"], [-0.5, 0.25, 0.0])
    _, _, _, truncated, info = env.step(ACCEL)
    assert truncated and info["termination"] == "time_limit"
    assert actuator.last_applied.is_neutral, "an ended episode releases the controls"
    env.close()
    assert not actuator.closed, "an actuator the caller passed in stays the caller's"
    actuator.close()
    restart(sim_window)
