"""The process-wide safety net, exercised in child processes that really get signals."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

CHILD = r"""
import os, signal, sys, time
from pixeldrive.actuation import Controls, RecordingActuator

out, mode = sys.argv[1], sys.argv[2]

def mirror(c):
    # Atomic replace, so the parent never reads a half-written file.
    with open(out + ".tmp", "w") as f:
        f.write(f"{c.steer} {c.accel} {c.brake}")
    os.replace(out + ".tmp", out)

def snapshot(suffix):
    with open(out) as src, open(out + suffix, "w") as dst:
        dst.write(src.read())

if mode == "chain":
    def handler(signum, frame):
        snapshot(".chained")
        sys.exit(7)
    signal.signal(signal.SIGTERM, handler)

act = RecordingActuator(on_apply=mirror, max_steer_rate=None)
act.send(Controls(0.5, 1.0, 0.0))
if mode == "crash":
    raise RuntimeError("policy crashed")
if mode == "exit":
    sys.exit(0)
try:
    # Inside the try: the parent may signal as soon as it reads this line.
    print("ready", flush=True)
    while True:
        act.send(Controls(0.5, 1.0, 0.0))
        time.sleep(0.001)
except KeyboardInterrupt:
    snapshot(".at_interrupt")
    sys.exit(5)
"""

DRIVING = "0.5 1.0 0.0"
NEUTRAL = "0.0 0.0 0.0"


def start(out: Path, mode: str, env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-c", CHILD, str(out), mode],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_ready(proc: subprocess.Popen[str], out: Path) -> None:
    line = proc.stdout.readline()
    assert line.strip() == "ready", proc.stderr.read()
    # The child is driving before the signal, so a neutral file afterwards means
    # something actually put it there.
    assert out.read_text() == DRIVING


@pytest.fixture
def out(tmp_path: Path) -> Path:
    return tmp_path / "last_controls"


def test_sigterm_goes_neutral_then_dies_by_sigterm(out, child_env) -> None:
    proc = start(out, "loop", child_env)
    try:
        wait_ready(proc, out)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == -signal.SIGTERM
    finally:
        proc.kill()
        proc.wait()
    assert out.read_text() == NEUTRAL


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGQUIT])
def test_hangup_and_quit_go_neutral_then_die_by_the_signal(out, child_env, sig) -> None:
    # closing the terminal (SIGHUP) or Ctrl-\ (SIGQUIT) must not leave a key held
    proc = start(out, "loop", child_env)
    try:
        wait_ready(proc, out)
        proc.send_signal(sig)
        assert proc.wait(timeout=10) == -sig
    finally:
        proc.kill()
        proc.wait()
    assert out.read_text() == NEUTRAL


def test_sigint_goes_neutral_before_keyboard_interrupt(out, child_env) -> None:
    proc = start(out, "loop", child_env)
    try:
        wait_ready(proc, out)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10) == 5, proc.stderr.read()
    finally:
        proc.kill()
        proc.wait()
    # Neutral was already applied when the program saw KeyboardInterrupt.
    assert Path(str(out) + ".at_interrupt").read_text() == NEUTRAL
    assert out.read_text() == NEUTRAL


def test_previous_sigterm_handler_runs_after_neutral(out, child_env) -> None:
    proc = start(out, "chain", child_env)
    try:
        wait_ready(proc, out)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 7, proc.stderr.read()
    finally:
        proc.kill()
        proc.wait()
    assert Path(str(out) + ".chained").read_text() == NEUTRAL
    assert out.read_text() == NEUTRAL


@pytest.mark.parametrize(("mode", "code"), [("crash", 1), ("exit", 0)])
def test_exit_without_close_goes_neutral(out, child_env, mode, code) -> None:
    proc = start(out, mode, child_env)
    _, stderr = proc.communicate(timeout=10)
    assert proc.returncode == code
    if mode == "crash":
        assert "policy crashed" in stderr
    assert out.read_text() == NEUTRAL
