"""TORCS for real: launched headless from its profile, driven through XTest, read from its HUD.

Runs wherever TORCS is installed (`PIXELDRIVE_TORCS=1 bash scripts/bootstrap.sh`; CI does).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import cv2
import mss
import numpy as np
import pytest
from pixeldrive.actuation import Controls, make_actuator

from pixeldrive.games import load_profile
from pixeldrive.launch import GameLauncher
from pixeldrive.reward.hud import HudReader

TORCS_BIN = "/usr/lib/x86_64-linux-gnu/torcs/torcs-bin"
pytestmark = pytest.mark.skipif(not Path(TORCS_BIN).exists() or shutil.which("Xvfb") is None,
                                reason="TORCS or Xvfb not installed (sudo apt-get install torcs "
                                "xvfb, or PIXELDRIVE_TORCS=1 bash scripts/bootstrap.sh)")


def _alive(pid: int) -> bool:
    """Whether process `pid` still runs (a zombie counts as gone): other TORCS runs on the
    same machine are none of this test's business, so it follows its own game's pid only."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _grab(shot: mss.base.MSSBase, region: object) -> np.ndarray:
    r = region
    img = np.array(shot.grab({"left": r.left, "top": r.top, "width": r.width,
                              "height": r.height}))
    return np.ascontiguousarray(img[:, :, 2::-1])  # BGRA -> RGB


def _scenery_change(a: np.ndarray, b: np.ndarray) -> float:
    """Mean gray change of the horizon band (hills, trees, walls) between two frames: small
    while the car runs straight on, large once its heading swings (the camera turns with it)."""
    ga, gb = (cv2.cvtColor(f[140:250], cv2.COLOR_RGB2GRAY).astype(np.float32) for f in (a, b))
    return float(np.abs(ga - gb).mean())


def _keys_down(display_name: str, names: list[str]) -> list[str]:
    from Xlib import XK
    from Xlib import display as xdisplay

    d = xdisplay.Display(display_name)
    try:
        keymap = d.query_keymap()
        down = []
        for name in names:
            code = d.keysym_to_keycode(XK.string_to_keysym(name))
            if keymap[code // 8] & (1 << (code % 8)):
                down.append(name)
        return down
    finally:
        d.close()


def test_launch_drive_steer_restart_and_stop() -> None:
    profile = load_profile("torcs")
    hud = HudReader.from_profile(profile)
    launcher = GameLauncher(profile, track="g-track-1")
    with launcher:
        game_pid = launcher.process.pid
        display = launcher.display
        assert display is not None
        act = make_actuator("xtest", **profile.actuator_kwargs("xtest", display))
        try:
            region = launcher.window.region
            with mss.MSS(display=display) as shot:
                launcher.wait_ready()
                start = _grab(shot, region)
                assert hud.read(start) == {"speed": 0, "lap": 0}
                t0 = time.monotonic()
                while time.monotonic() - t0 < 5.0:
                    act.send(Controls(0.0, 1.0, 0.0))
                    time.sleep(0.05)
                fast = _grab(shot, region)
                assert hud.speed_kmh(fast) > 60
                time.sleep(0.5)
                straight = _grab(shot, region)
                act.send(Controls(-1.0, 1.0, 0.0))
                time.sleep(1.2)
                turned = _grab(shot, region)
                act.neutral()
                if os.environ.get("PIXELDRIVE_TORCS_FRAMES"):
                    np.savez(os.environ["PIXELDRIVE_TORCS_FRAMES"], fast=fast,
                             straight=straight, turned=turned)
                # The camera follows the car's heading: steering swings the scenery.
                assert _scenery_change(straight, turned) > max(
                    10.0, 3 * _scenery_change(fast, straight))
                launcher.restart()
                launcher.wait_ready()
                restarted = _grab(shot, region)
                assert hud.speed_kmh(restarted) is not None and hud.speed_kmh(restarted) <= 2
                assert hud.lap(restarted) == 0
        finally:
            act.close()
        assert _keys_down(display, ["Up", "Down", "Left", "Right"]) == []
    assert not launcher.running() and launcher.home is not None and not launcher.home.exists()
    assert not _alive(game_pid)


def test_sigterm_stops_the_game_and_its_display(tmp_path: Path) -> None:
    script = textwrap.dedent(f"""
        import sys, time
        from pixeldrive.launch import GameLauncher
        g = GameLauncher("torcs", track="g-track-1").start()
        open({str(tmp_path / 'ready')!r}, "w").write(f"{{g.display}} {{g.process.pid}}")
        time.sleep(120)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=Path(__file__).parents[2])
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / "ready").exists():
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        time.sleep(0.2)  # the file is written in one call; let it be closed
        display, pid = (tmp_path / "ready").read_text().split()
        game_pid = int(pid)
        assert _alive(game_pid)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) != 0
    finally:
        if proc.poll() is None:
            proc.kill()
    time.sleep(0.5)
    assert not _alive(game_pid)
    assert not os.path.exists(f"/tmp/.X11-unix/X{display.lstrip(':')}")
