from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from pixeldrive.actuation import safety

REPO_ROOT = Path(__file__).resolve().parents[2]


class FakeClock:
    """A monotonic clock the test moves by hand."""

    def __init__(self, start: float = 0.0) -> None:
        self.now = start

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture(autouse=True)
def no_leaked_actuators() -> Iterator[None]:
    before = set(map(id, safety.live_actuators()))
    yield
    leaked = [a for a in safety.live_actuators() if id(a) not in before]
    for actuator in leaked:
        actuator.close()
    assert not leaked, f"test left actuators open: {leaked}"


@pytest.fixture
def child_env() -> dict[str, str]:
    """Environment for a child python that imports this checkout's ``actuation``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO_ROOT), env.get("PYTHONPATH", "")) if p)
    return env


def _display_is_free(n: int) -> bool:
    return not (Path(f"/tmp/.X{n}-lock").exists() or Path(f"/tmp/.X11-unix/X{n}").exists())


def _wait_for_display(name: str, proc: subprocess.Popen[bytes], timeout: float) -> bool:
    from Xlib import display
    from Xlib.error import DisplayError

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return False
        try:
            display.Display(name).close()
            return True
        except DisplayError:
            time.sleep(0.05)
    return False


@pytest.fixture(scope="session")
def xvfb_display() -> Iterator[str]:
    """A private Xvfb server for the whole session; yields its display name, e.g. ':93'."""
    for n in range(90, 151):
        if not _display_is_free(n):
            continue
        name = f":{n}"
        proc = subprocess.Popen(
            ["Xvfb", name, "-screen", "0", "320x240x24", "-nolisten", "tcp", "-noreset"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        if _wait_for_display(name, proc, timeout=10.0):
            break
        # Lost a race for this number with another server, or it failed: try the next.
        proc.kill()
        proc.wait()
    else:
        raise RuntimeError("could not start Xvfb on any display from :90 to :150")
    try:
        yield name
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
