"""`play --source screen`: headless runs, a sim checkpoint on the screen, Ctrl-C, clear errors."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from screen_testlib import REPO_ROOT, XConnection

from pixeldrive.cli import build_parser, main
from pixeldrive.cli.play import run_play_screen
from pixeldrive.play_screen import ScreenPlayOptions, play_screen


def play_args(*argv: str) -> argparse.Namespace:
    """`pixeldrive play --source screen ARGV`, parsed."""
    return build_parser().parse_args(["play", "--source", "screen", *argv])


def test_headless_run_starts_its_own_display_and_window() -> None:
    before = os.environ.get("DISPLAY")
    lines: list[str] = []
    # 10 Hz leaves each step 100 ms, so the check holds on a loaded 2-core machine too; the
    # 20 Hz figures are screen_latency.py's
    options = ScreenPlayOptions("pixeldrive", headless=True, episodes=2, max_steps=15,
                                control_hz=10, track_seed="circle")
    reports = play_screen(options, log=lines.append)
    assert [r.steps for r in reports] == [15, 15]
    # the mechanism, not the machine's load: every episode runs to its step limit, keeps the
    # 10 Hz grid on average, and a late step is counted as an overrun, never silently lost
    assert all(r.termination == "time_limit" for r in reports), reports
    assert all(r.mean_hz == pytest.approx(10, rel=0.15) for r in reports), reports
    assert all(r.overruns <= 3 for r in reports), reports
    assert all(r.loop_p99_ms is not None for r in reports)
    assert "with random through <XTestKeyboard" in lines[0]
    assert lines[-1].startswith("episode 2: 15 steps")
    assert os.environ.get("DISPLAY") == before, "the virtual display is gone again"


def test_a_sim_checkpoint_drives_the_screen_unchanged(sim_window, tmp_path) -> None:
    from pixeldrive.agents import make_agent
    from pixeldrive.checkpoint import save_checkpoint
    from pixeldrive.config import load_config

    cfg = load_config("d3qn")
    agent = make_agent(cfg, (4, 128, 128), cfg.env.discrete.n_actions, "cpu",
                       np.random.default_rng(0))
    meta = {"config": cfg.model_dump(mode="json"), "obs_shape": [4, 128, 128],
            "n_actions": cfg.env.discrete.n_actions}
    ckpt = save_checkpoint(tmp_path / "checkpoints", "step-0", agent.modules(),
                           agent.optimizers(), meta)
    lines: list[str] = []
    options = ScreenPlayOptions("pixeldrive", checkpoint=str(ckpt), title=sim_window.title,
                                episodes=1, max_steps=6)
    reports = play_screen(options, log=lines.append)
    assert reports[0].steps == 6 and reports[0].termination == "time_limit"
    assert lines[0] == f"agent: d3qn from {ckpt}"


def test_ctrl_c_stops_with_every_key_released(sim_window) -> None:
    script = textwrap.dedent("""
        import sys
        import numpy as np
        import pixeldrive.play_screen as ps
        # full throttle, so a key is certainly down when Ctrl-C comes
        ps.make_policy = lambda *a, **k: (lambda obs: np.array([0.0, 1.0, 0.0], np.float32))
        ps.play_screen(ps.ScreenPlayOptions("pixeldrive", title=sys.argv[1], episodes=0,
                                            max_steps=100000))
    """)
    resets = sim_window.last()["resets"]
    proc = subprocess.Popen([sys.executable, "-c", script, sim_window.title], cwd=REPO_ROOT,
                            env={**os.environ, "DISPLAY": sim_window.display},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # after the run's own reset, so no row left from an earlier test can pass for it
        sim_window.wait_for(lambda r: r["resets"] > resets and "accel" in r["keys"], timeout=20)
        with XConnection(sim_window.display) as conn:
            assert conn.keys_down() == {"Up"}
            proc.send_signal(signal.SIGINT)
            out, _ = proc.communicate(timeout=10)
            assert conn.keys_down() == set()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, out
    assert "interrupted after 0 complete episodes; controls released" in out
    assert sim_window.wait_for(lambda r: r["keys"] == [])["accel"] == 0.0


def test_command_errors_are_clear(sim_window, capsys) -> None:
    assert main(["play", "--source", "screen", "--title", "no such game"]) == 2
    err = capsys.readouterr().err
    assert "'no such game'" in err and sim_window.title in err
    with pytest.raises(ValueError, match="cannot run --headless"):
        run_play_screen(play_args("--policy", "keyboard-passthrough", "--headless"))
    with pytest.raises(ValueError, match="needs --checkpoint"):
        run_play_screen(play_args("--policy", "checkpoint"))
    with pytest.raises(ValueError, match="--track sets up the race"):
        run_play_screen(play_args("--game", "torcs", "--track", "g-track-1"))
    with pytest.raises(ValueError, match="--track is for games launched"):
        run_play_screen(play_args("--headless", "--track", "g-track-1"))
    with pytest.raises(ValueError, match="--video records the sim"):
        run_play_screen(play_args("--video", "out.mp4"))
    with pytest.raises(ValueError, match="--episodes must be 0"):
        run_play_screen(play_args("--episodes", "-1"))


def test_window_command_is_registered() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    window = sub.choices["window"]
    text = window.format_help()
    for option in ("--track-seed", "--camera", "--size", "--fps", "--truth-log",
                   "--max-seconds", "--list"):
        assert option in text
    assert "truth log rows" in text


def test_hud_stats_count_laps_after_the_first_and_ignore_misreads() -> None:
    from pixeldrive.play_screen import HudStats

    stats = HudStats(stable=2)
    # grid (lap 0), the line at t=2 (lap 1), a one-frame misread 7, lap 2 at t=40, lap 3 at t=75
    laps = [0, 0, 1, 1, 1, 7, 1, 2, 2, 2, 3, 3]
    times = [0, 1, 2, 3, 10, 20, 30, 40, 41, 50, 75, 76]
    speeds = [0, 10, 50, None, 100, 120, 80, 90, 90, 90, 100, 60]
    for t, lap, v in zip(times, laps, speeds, strict=True):
        stats.add({"hud": {"lap": lap, "speed": v}, "reward_info": {"off_road": v == 120}}, t)
    out = stats.fields()
    # lap 1 believed at t=3 (second reading), lap 2 at t=41, lap 3 at t=76
    assert out["laps"] == 2
    assert out["lap_times"] == [38.0, 35.0]
    assert out["max_speed_kmh"] == 120
    assert out["mean_speed_kmh"] == round(790 / 11, 1)
    assert out["off_road_steps"] == 1
    # the off-road step (t=20) was in the lap that ended at t=41; the next one was clean
    assert out["clean_laps"] == 1


def test_hud_stats_say_nothing_without_a_hud() -> None:
    from pixeldrive.play_screen import HudStats

    stats = HudStats()
    stats.add({"hud": {}, "reward_info": {}}, 0.0)
    assert stats.fields() == {"laps": None, "lap_times": None, "max_speed_kmh": None,
                              "mean_speed_kmh": None, "off_road_steps": None,
                              "clean_laps": None}


def test_full_throttle_policy_holds_the_accelerator_with_the_wheel_straight() -> None:
    from pixeldrive.play_screen import POLICIES, make_policy

    assert "full-throttle" in POLICIES
    act = make_policy("full-throttle", env=None, agent=None)
    for _ in range(3):
        np.testing.assert_array_equal(act(np.zeros((4, 128, 128), np.uint8)), [0.0, 1.0, 0.0])


def test_road_follower_policy_reads_the_picture_and_the_hud_speed() -> None:
    from pixeldrive.games import load_profile
    from pixeldrive.play_screen import make_policy

    class FakeScreen:
        profile = load_profile("torcs")
        steps = 0
        last_hud = {"speed": 40}
        unwrapped = None
        last_frame = np.full((480, 640, 3), 120, np.uint8)  # all gray: road everywhere

    screen = FakeScreen()
    screen.unwrapped = screen
    act = make_policy("road-follower", screen, None)
    steer, accel, brake = act(np.zeros((4, 128, 128), np.uint8))
    # a straight, empty road below its target speed: wheel straight, throttle, no brake
    assert abs(steer) < 0.05 and accel > 0.5 and brake == 0.0
    screen.profile = load_profile("torcs-chase")  # no road_follower section
    with pytest.raises(ValueError, match="no `road_follower` section"):
        make_policy("road-follower", screen, None)
