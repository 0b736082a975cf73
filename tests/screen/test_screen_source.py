"""Screen-v0 reading a frame source of our own (synthetic frames): no display, no window."""

from __future__ import annotations

import time

import numpy as np
import pytest
from pixeldrive.actuation import NullActuator
from pixeldrive.capture import CaptureError, Frame, FrameSource, Region, ScreenCapture, WindowSource

from pixeldrive.envs.screen import ScreenEnv
from pixeldrive.games import ResetConfig, load_profile

ACCEL = np.array([0.0, 1.0, 0.0], np.float32)


class GrayFrames:
    """Frame k is uniformly gray level 10·k (its gray preprocessing is 10·k too); after
    `count` frames a grab fails as the end of a video would."""

    def __init__(self, count: int, size: tuple[int, int] = (96, 64)) -> None:
        self.count, self.size, self.grabs, self.closed = count, size, 0, False

    def grab(self) -> Frame:
        if self.grabs >= self.count:
            raise CaptureError(f"no frame after the {self.count}th")
        w, h = self.size
        image = np.full((h, w, 3), 10 * self.grabs, np.uint8)
        frame = Frame(image, time.monotonic(), self.grabs, False, Region(0, 0, w, h))
        self.grabs += 1
        return frame

    def close(self) -> None:
        self.closed = True


def levels(obs: np.ndarray) -> list[int]:
    """The gray level of each stacked frame, which must be uniform."""
    assert all((f == f[0, 0]).all() for f in obs)
    return [int(f[0, 0]) for f in obs]


@pytest.fixture
def profile():
    # no reset keys: nothing here has a keyboard to press them on
    return load_profile("pixeldrive").model_copy(update={"reset": ResetConfig()})


def test_frame_sources_are_typed_by_what_they_do(vdisplay) -> None:
    assert isinstance(GrayFrames(1), FrameSource)
    assert not isinstance(GrayFrames(1), WindowSource), "it follows no window"
    with ScreenCapture(region="0,0,64,48", display=vdisplay.name) as capture:
        assert isinstance(capture, WindowSource) and capture.window is None
        assert capture.grab().image.shape == (48, 64, 3)


def test_an_env_driven_end_to_end_from_synthetic_frames(profile, monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)  # a given source needs no display
    source = GrayFrames(count=8)
    env = ScreenEnv(profile, source=source, actuator="null", control_hz=50, max_steps=4)
    try:
        assert isinstance(env.actuator, NullActuator)
        obs, info = env.reset()
        assert levels(obs) == [0, 0, 0, 0] and info["frame_index"] == 0
        for expected in ([0, 0, 0, 10], [0, 0, 10, 20], [0, 10, 20, 30]):
            obs, reward, terminated, truncated, info = env.step(ACCEL)
            assert levels(obs) == expected and not (terminated or truncated)
        np.testing.assert_allclose(info["action_in_flight"], ACCEL)
        np.testing.assert_allclose(env.actuator.last_applied.as_array(), ACCEL)
        obs, reward, terminated, truncated, info = env.step(ACCEL)
        assert levels(obs) == [10, 20, 30, 40]
        assert truncated and info["termination"] == "time_limit"
        assert env.actuator.last_applied.is_neutral, "an ended episode releases the controls"
        assert info["region"] == "0,0,96,64" and reward == 0.0

        # frames 5, 6, 7, then the source runs dry: the episode ends, nothing left applied
        obs, _ = env.reset()
        assert levels(obs) == [50] * 4
        env.step(ACCEL)
        env.step(ACCEL)
        obs, reward, terminated, truncated, info = env.step(ACCEL)
        assert truncated and not terminated and info["termination"] == "capture_failed"
        assert "no frame after the 8th" in info["error"]
        assert levels(obs) == [50, 50, 60, 70], "the last observation stays"
        assert env.actuator.last_applied.is_neutral
    finally:
        env.close()
    assert not source.closed, "a source the caller passed in stays the caller's"


class SpeedFromGray:
    """A HUD reader whose speed is the frame's gray level / 10 (None at level 50: unread)."""

    def read(self, image: np.ndarray) -> dict[str, int | None]:
        level = int(image[0, 0, 0]) // 10
        return {"speed": None if level == 5 else [9, 2, 0, 3, 1, None, 0, 0, 0][level]}


def test_a_hud_speed_at_or_under_stuck_speed_ends_the_episode(profile, monkeypatch) -> None:
    from pixeldrive.games import RewardConfig

    monkeypatch.delenv("DISPLAY", raising=False)
    # pixel-change stuck never fires (threshold 0); 3 slow readings in a row end it
    slow = profile.model_copy(update={"reward": RewardConfig(stuck_steps=3, stuck_threshold=0.0,
                                                            stuck_speed=2)})
    env = ScreenEnv(slow, source=GrayFrames(count=20), actuator="null", control_hz=50)
    env._hud = SpeedFromGray()
    try:
        env.reset()  # frame 0: 9 km/h
        # frames 1..7 read 2, 0, 3 (breaks the run), 1, unread (neither), 0, 0 → the third
        # slow reading in a row comes with frame 7
        ends = [env.step(ACCEL)[2] for _ in range(7)]
        assert ends == [False] * 6 + [True]
        assert env.actuator.last_applied.is_neutral
    finally:
        env.close()
    off = profile.model_copy(update={"reward": RewardConfig(stuck_steps=3, stuck_threshold=0.0)})
    env = ScreenEnv(off, source=GrayFrames(count=20), actuator="null", control_hz=50)
    env._hud = SpeedFromGray()
    try:
        env.reset()
        assert not any(env.step(ACCEL)[2] for _ in range(8)), "no stuck_speed: speed is ignored"
    finally:
        env.close()


class WhiteFrames(GrayFrames):
    """Every frame pure white, 64 wide and 64 high."""

    def grab(self) -> Frame:
        frame = super().grab()
        frame.image[:] = 255
        return frame


def test_the_profiles_mask_is_black_in_observations_and_not_in_the_picture(profile) -> None:
    # the left half (x 0-31 of 64) blanked: columns 0-63 of the 128-wide observation go black
    masked = profile.model_copy(update={"mask": ["0,0,32,64"]})
    env = ScreenEnv(masked, source=WhiteFrames(count=5, size=(64, 64)), actuator="null",
                    control_hz=50, render_mode="rgb_array")
    try:
        obs, _ = env.reset()
        assert (obs[-1][:, :62] == 0).all() and (obs[-1][:, 66:] == 255).all()
        assert (env.render() == 255).all(), "the HUD reader and the reward see the picture"
    finally:
        env.close()


def test_a_mask_that_is_not_a_rectangle_is_refused_naming_it() -> None:
    from pixeldrive.games import validate_profile
    from pixeldrive.validation import ConfigError

    data = load_profile("pixeldrive").model_dump(mode="json")
    with pytest.raises(ConfigError, match=r"mask\.1.*x,y,w,h"):
        validate_profile({**data, "mask": ["0,0,4,4", "0,0,4"]}, "p.yaml")


def test_a_hud_speed_under_crawl_speed_for_long_ends_the_episode(profile, monkeypatch) -> None:
    from pixeldrive.games import RewardConfig

    monkeypatch.delenv("DISPLAY", raising=False)
    # no stuck rule (threshold 0, no stuck_speed); 3 readings under 3 km/h in a row end it
    crawl = profile.model_copy(update={"reward": RewardConfig(
        stuck_threshold=0.0, crawl_speed=3, crawl_steps=3)})
    env = ScreenEnv(crawl, source=GrayFrames(count=20), actuator="null", control_hz=50)
    env._hud = SpeedFromGray()
    try:
        env.reset()  # frame 0: 9 km/h
        # frames 1..7 read 2, 0, 3 (not under 3: breaks the run), 1, unread (neither), 0, 0
        steps = [env.step(ACCEL) for _ in range(7)]
        assert [s[2] for s in steps] == [False] * 6 + [True]
        assert steps[-1][4]["termination"] == "crawling"
        assert env.actuator.last_applied.is_neutral
    finally:
        env.close()
