"""`pixeldrive window` driven from another process through XTest, checked by its truth log."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from pixeldrive.actuation import Controls, XTestKeyboard
from pixeldrive.capture import ScreenCapture
from screen_testlib import SimWindowProcess, XConnection, heading_change, restart

from pixeldrive.window import WindowConfig, parse_size, ppm_bytes


@pytest.fixture
def keyboard(sim_window: SimWindowProcess):
    restart(sim_window)
    kb = XTestKeyboard(sim_window.display, max_steer_rate=None)
    yield kb
    kb.close()


def drive(kb: XTestKeyboard, controls: Controls, seconds: float) -> None:
    kb.send(controls)
    time.sleep(seconds)


def test_accel_makes_the_true_speed_rise(sim_window, keyboard) -> None:
    start = sim_window.last()
    drive(keyboard, Controls(0.0, 1.0, 0.0), 1.2)
    row = sim_window.last()
    keyboard.neutral()
    held = [r for r in sim_window.rows() if r["tick"] > start["tick"] and "accel" in r["keys"]]
    # 8 m/s^2 of traction: about 9 m/s after 1.2 s, less the time the key takes to arrive.
    assert row["speed"] > 6.0, row
    assert row["distance"] > 3.0, row
    assert len(held) >= 40  # about 1.2 s of 50 Hz physics steps saw the key down
    assert all(r["accel"] == 1.0 and r["brake"] == 0.0 for r in held)


def test_neutral_coasts_slowly_and_brake_stops(sim_window, keyboard) -> None:
    drive(keyboard, Controls(0.0, 1.0, 0.0), 1.0)
    keyboard.neutral()
    released = sim_window.wait_for(lambda r: r["keys"] == [])
    time.sleep(1.0)
    coasted = sim_window.last()
    rows = [r for r in sim_window.rows() if released["tick"] <= r["tick"] <= coasted["tick"]]
    assert all(r["keys"] == [] for r in rows)
    speeds = [r["speed"] for r in rows]
    assert np.all(np.diff(speeds) <= 0), "a coasting car never speeds up"
    # drag and rolling resistance take well under 1 m/s per second at this speed
    assert 0.0 < speeds[0] - speeds[-1] < 1.5, (speeds[0], speeds[-1])
    drive(keyboard, Controls(0.0, 0.0, 1.0), 1.2)
    assert sim_window.last()["speed"] == 0.0


@pytest.mark.parametrize(("steer", "sign"), [(-1.0, 1.0), (1.0, -1.0)], ids=["left", "right"])
def test_steering_turns_the_way_it_says(sim_window, keyboard, steer: float, sign: float) -> None:
    drive(keyboard, Controls(0.0, 1.0, 0.0), 0.8)
    before = sim_window.last()
    assert abs(before["angle"]) < 0.05
    drive(keyboard, Controls(steer, 0.6, 0.0), 0.6)
    after = sim_window.last()
    keyboard.neutral()
    # left: heading grows (counter-clockwise) and the car points left of the track (angle > 0)
    assert sign * heading_change(before, after) > 0.15, (before, after)
    assert sign * after["angle"] > 0.1, after
    expected = "left" if steer < 0 else "right"
    assert any(expected in r["keys"] for r in sim_window.rows() if r["tick"] > before["tick"])


def test_captured_frames_change_only_while_the_car_moves(sim_window, keyboard) -> None:
    with ScreenCapture(window=sim_window.title, display=sim_window.display,
                       match="exact") as cap:
        assert cap.region.size == (320, 240)
        cap.grab()
        time.sleep(0.1)
        assert cap.grab().duplicate, "a car standing on the grid shows a still picture"
        keyboard.send(Controls(0.0, 1.0, 0.0))
        time.sleep(0.5)
        frames = []
        for _ in range(6):
            time.sleep(0.07)  # longer than one drawn frame at 30 fps
            frames.append(cap.grab())
        keyboard.neutral()
    assert not any(f.duplicate for f in frames[1:])
    pairs = zip(frames[:-1], frames[1:], strict=True)
    changes = [np.abs(a.image.astype(int) - b.image).mean() for a, b in pairs]
    assert min(changes) > 0.5, changes


def test_reset_key_puts_the_car_back_on_the_grid(sim_window, keyboard) -> None:
    drive(keyboard, Controls(0.0, 1.0, 0.0), 0.6)
    keyboard.neutral()
    assert sim_window.last()["distance"] > 0.5
    row = restart(sim_window)
    assert row["distance"] == 0.0 and row["speed"] == 0.0


def test_window_list_shows_the_sim_window(sim_window) -> None:
    out = subprocess.run([sys.executable, "-m", "pixeldrive", "window", "--list"],
                         capture_output=True, text=True, timeout=30,
                         env={"DISPLAY": sim_window.display, "PATH": ""})
    assert out.returncode == 0, out.stderr
    assert f"0,0,320,240  {sim_window.title}" in out.stdout


def test_no_key_is_left_down_when_the_keyboard_closes(sim_window, keyboard) -> None:
    keyboard.send(Controls(-1.0, 1.0, 0.0))
    with XConnection(sim_window.display) as conn:
        assert conn.keys_down() == {"Left", "Up"}
        keyboard.close()
        assert conn.keys_down() == set()
    assert sim_window.wait_for(lambda r: r["keys"] == [])["keys"] == []


def test_window_settings_are_checked() -> None:
    assert parse_size("800x600") == (800, 600)
    for bad in ("800", "x600", "800x", "axb"):
        with pytest.raises(ValueError, match="WIDTHxHEIGHT"):
            parse_size(bad)
    with pytest.raises(ValueError, match="--camera"):
        WindowConfig(camera="side")
    with pytest.raises(ValueError, match="five different keys"):
        WindowConfig(reset_key="Up")
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    assert ppm_bytes(rgb) == b"P6 3 2 255\n" + rgb.tobytes()


def test_window_without_display_fails_clearly() -> None:
    out = subprocess.run([sys.executable, "-m", "pixeldrive", "window", "--max-seconds", "1"],
                         capture_output=True, text=True, timeout=30,
                         env={"DISPLAY": ":9876", "PATH": ""})
    assert out.returncode == 2
    assert "cannot open a window" in out.stderr and ":9876" in out.stderr
