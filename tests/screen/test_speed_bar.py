"""The profile's speed bar: drawn into live frames, into relabelled recordings, left in
place by the view shift."""

from __future__ import annotations

import time

import numpy as np
import pytest
from pixeldrive.capture import Frame, Region

from pixeldrive.agents.augment import ViewShift
from pixeldrive.data import Dataset, DatasetWriter
from pixeldrive.games import ResetConfig, load_profile, validate_profile
from pixeldrive.line_teacher import LineTeacherConfig
from pixeldrive.relabel import relabel_dataset
from pixeldrive.speed_bar import SpeedBarConfig, SpeedHold, paint_speed_bar
from pixeldrive.validation import ConfigError

# 40 × 20 frame: the box is x 10-29 (20 px), y 5-9 (5 rows); the bar fills rows 6-8 and at
# most 19 columns, 100 km/h per column at this scale
BAR = SpeedBarConfig(box=(0.25, 0.25, 0.5, 0.25), full_scale_kmh=1900.0)


def test_the_bar_is_as_long_as_the_speed_worked_out_by_hand() -> None:
    frame = np.full((20, 40), 77, np.uint8)
    paint_speed_bar(frame, 250.0, BAR)  # 2.5 columns: 10 and 11 white, 12 at half
    assert BAR.pixels(20, 40) == (10, 5, 20, 5)
    assert (frame[6:9, 10:12] == 255).all()
    assert (frame[6:9, 12] == 128).all()
    assert (frame[6:9, 13:30] == 0).all() and (frame[[5, 9], 10:30] == 0).all()
    outside = np.ones_like(frame, bool)
    outside[5:10, 10:30] = False
    assert (frame[outside] == 77).all(), "nothing outside the box changes"
    full = paint_speed_bar(np.zeros((20, 40), np.uint8), 5000.0, BAR)
    assert (full[6:9, 10:29] == 255).all() and (full[6:9, 29] == 0).all(), \
        "clipped at full scale, one black column left at the right end"
    assert (paint_speed_bar(np.full((20, 40), 9, np.uint8), float("nan"), BAR)[5:10, 10:30]
            == 0).all()


def test_the_hold_keeps_the_last_speed_read() -> None:
    hold = SpeedHold()
    assert [hold(s) for s in (None, 120.0, None, float("nan"), 80.0)] == [0, 120, 120, 120, 80]
    hold.reset()
    assert hold(None) == 0


def test_the_view_shift_leaves_the_bar_in_place() -> None:
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (30, 20, 40), dtype=np.uint8)
    for k, f in enumerate(frames):
        f[4:11, 9:31] = 0  # the blanked box the bar sits in
        paint_speed_bar(f, 60.0 * k, BAR)
    static = ViewShift.static_pixels(frames)
    assert static[5:10, 10:30].all(), "the bar's box is one still blob, moving bar and all"
    shift = ViewShift(0.5, 0.2, 0.1, 0.5, 1.0, static)
    stacks = frames[:4][None]
    out, _ = shift(stacks, np.zeros((1, 3), np.float32), np.random.default_rng(1))
    assert np.array_equal(out[0, :, 5:10, 10:30], stacks[0, :, 5:10, 10:30])
    assert not np.array_equal(out, stacks), "the scene around it did move"


def test_a_speed_bar_is_checked_with_the_profile() -> None:
    data = load_profile("torcs").model_dump(mode="json")
    with pytest.raises(ConfigError, match=r"speed_bar.*inside"):
        validate_profile({**data, "speed_bar": {"box": [0.9, 0.5, 0.2, 0.1]}}, "p.yaml")
    with pytest.raises(ConfigError, match=r"speed_bar.*hud has no speed"):
        validate_profile({**data, "hud": {}}, "p.yaml")
    assert validate_profile(data, "p.yaml").speed_bar is not None


class GrayFrames:
    """Frame k: 40 wide, 20 high, uniformly gray level 10·k."""

    def __init__(self) -> None:
        self.grabs = 0

    def grab(self) -> Frame:
        image = np.full((20, 40, 3), 10 * self.grabs, np.uint8)
        self.grabs += 1
        return Frame(image, time.monotonic(), self.grabs - 1, False, Region(0, 0, 40, 20))

    def close(self) -> None:
        pass


class SpeedFromGray:
    """A HUD reader for uniform gray frames: frame k (level 10·k) reads km/h from a table,
    None where it is unreadable."""

    SPEEDS = [0, 380, None, 950, None, 1900]

    def read(self, image: np.ndarray) -> dict[str, int | None]:
        return {"speed": self.SPEEDS[int(image[0, 0, 0]) // 10]}


def test_the_env_draws_the_hud_speed_in_every_observation(monkeypatch) -> None:
    from pixeldrive.envs.screen import ScreenEnv

    monkeypatch.delenv("DISPLAY", raising=False)
    profile = load_profile("pixeldrive").model_copy(
        update={"reset": ResetConfig(), "speed_bar": BAR})
    env = ScreenEnv(profile, source=GrayFrames(), actuator="null",
                    control_hz=50, size=40)
    env._hud = SpeedFromGray()
    try:
        obs, _ = env.reset()  # 0 km/h; then 380, unread (holds 380), 950, unread, 1900
        lengths = [int((obs[-1][14, 10:30] == 255).sum())]
        for _ in range(5):
            obs = env.step(np.array([0.0, 1.0, 0.0], np.float32))[0]
            lengths.append(int((obs[-1][14, 10:30] == 255).sum()))
        # the 40-px observation's box is x 10-29, y 10-19 (rows 11-18 lit); 100 km/h a column
        assert lengths == [0, 3, 3, 9, 9, 19]
        assert (obs[-1][11:19, 10:29] == 255).all() and (obs[-1][:, :10] == 50).all()
    finally:
        env.close()


def _write(root, frames, speeds, meta) -> None:
    with DatasetWriter(root, source="screen", game_profile="torcs") as w:
        w.begin_episode(frames[0], {"hud": {"speed": speeds[0]}}, meta=meta)
        for t in range(1, len(frames)):
            w.add_step(np.zeros(3, np.float32), 0.0, False, t == len(frames) - 1, frames[t],
                       {"hud": {"speed": speeds[t]}})
        w.end_episode()


def test_relabel_draws_the_bar_into_frames_recorded_without_it(tmp_path) -> None:
    # 128 × 128 frames: the box is x 32-95, y 32-63, 100 km/h per column again
    bar = SpeedBarConfig(box=(0.25, 0.25, 0.5, 0.25), full_scale_kmh=6300.0)
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (6, 128, 128), dtype=np.uint8)
    speeds = [0.0, 380.0, None, 950.0, None, 1900.0]
    _write(tmp_path / "ref", frames, speeds, {"track": "g-track-1"})
    _write(tmp_path / "drawn", frames, speeds, {"track": "g-track-1", "speed_bar": {"box": 1}})
    for source in ("ref", "drawn"):
        relabel_dataset(tmp_path / source, tmp_path / "ref", tmp_path / "out",
                        LineTeacherConfig(), speed_bar=bar)
    painted, kept = Dataset(tmp_path / "out")[0], Dataset(tmp_path / "out")[1]
    assert [int((f[40, 32:96] == 255).sum()) for f in painted.frames] == [0, 3, 3, 9, 9, 19]
    outside = np.ones((128, 128), bool)
    outside[32:64, 32:96] = False
    assert np.array_equal(painted.frames[:, outside], frames[:, outside])
    assert painted.meta["speed_bar"]["full_scale_kmh"] == 6300.0
    assert np.array_equal(kept.frames, frames), "frames recorded with the bar are left be"
