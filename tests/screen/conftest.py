"""Fixtures for the screen tests: one Xvfb display per module and sim windows on it."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator

import pytest
from pixeldrive.actuation import safety
from pixeldrive.capture import VirtualDisplay
from screen_testlib import SCREEN, SimWindowProcess

_titles = itertools.count()


@pytest.fixture(scope="module")
def vdisplay() -> Iterator[VirtualDisplay]:
    with VirtualDisplay(size=SCREEN) as display:
        yield display


@pytest.fixture(scope="module")
def open_window(vdisplay: VirtualDisplay, tmp_path_factory: pytest.TempPathFactory
                ) -> Iterator[Callable[..., SimWindowProcess]]:
    """Factory: `open_window(*args)` starts a sim window with a fresh title; closed at the end."""
    opened: list[SimWindowProcess] = []

    def start(*args: str) -> SimWindowProcess:
        # A fresh title per window keeps a test from driving a window another one left behind.
        n = next(_titles)
        log = tmp_path_factory.mktemp("truth") / f"window-{n}.jsonl"
        window = SimWindowProcess(vdisplay.name, f"pixeldrive test {n}", log, args)
        opened.append(window)
        return window

    yield start
    for window in opened:
        window.close()


@pytest.fixture(scope="module")
def sim_window(open_window: Callable[..., SimWindowProcess]) -> SimWindowProcess:
    """One window shared by a module's tests (320x240 keeps the CPU free for the agent)."""
    return open_window("--size", "320x240", "--track-seed", "oval")


@pytest.fixture(autouse=True)
def no_leaked_actuators() -> Iterator[None]:
    before = set(map(id, safety.live_actuators()))
    yield
    leaked = [a for a in safety.live_actuators() if id(a) not in before]
    for actuator in leaked:
        actuator.close()
    assert not leaked, f"test left actuators open: {leaked}"
