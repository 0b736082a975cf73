"""Helpers for the screen tests: a `pixeldrive window` process and X keyboard/focus probes."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

_REPO_ROOT = str(Path(__file__).resolve().parents[2])
if _REPO_ROOT not in sys.path:
    sys.path.insert(0, _REPO_ROOT)

from Xlib import XK, X  # noqa: E402
from Xlib import display as xdisplay  # noqa: E402

from pixeldrive.window import launch_window, read_truth, stop_process  # noqa: E402

REPO_ROOT = _REPO_ROOT
SCREEN = (1024, 768)
ARROWS = ("Left", "Right", "Up", "Down")


class SimWindowProcess:
    """`pixeldrive window` in a subprocess, with its truth log."""

    def __init__(self, display: str, title: str, log: Path, args: tuple[str, ...] = ()) -> None:
        self.display, self.title, self.log = display, title, log
        self.proc = launch_window(["--truth-log", str(log), *args], title, display, timeout=20)
        start = self.wait_for(lambda r: True, event="start")
        self.window_id: int = start["window"]

    def rows(self, event: str | None = "tick") -> list[dict[str, Any]]:
        return read_truth(self.log, event) if self.log.exists() else []

    def last(self) -> dict[str, Any]:
        return self.wait_for(lambda r: True)

    def wait_for(self, predicate: Callable[[dict[str, Any]], bool], timeout: float = 5.0,
                 event: str | None = "tick", after: int = 0) -> dict[str, Any]:
        """The newest row (with tick > `after`) once `predicate` holds for it."""
        deadline = time.monotonic() + timeout
        row: dict[str, Any] | None = None
        while True:
            rows = [r for r in self.rows(event) if r.get("tick", 1) > after]
            if rows:
                row = rows[-1]
                if predicate(row):
                    return row
            if time.monotonic() > deadline:
                raise AssertionError(f"window {self.title!r}: no {event} row satisfied the "
                                     f"condition within {timeout} s; last: {row}")
            time.sleep(0.02)

    def focus(self) -> None:
        with XConnection(self.display) as conn:
            conn.focus(self.window_id)

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=10)

    def close(self) -> None:
        stop_process(self.proc)


class XConnection:
    """A second X client: reads the keyboard state as a game would, presses keys, sets focus."""

    def __init__(self, name: str) -> None:
        from Xlib.ext import xtest

        self.display = xdisplay.Display(name)
        self._xtest = xtest

    def __enter__(self) -> XConnection:
        return self

    def __exit__(self, *exc: object) -> None:
        self.display.close()

    def keys_down(self, keys: tuple[str, ...] = ARROWS) -> set[str]:
        keymap = self.display.query_keymap()
        down = set()
        for key in keys:
            code = self.display.keysym_to_keycode(XK.string_to_keysym(key))
            if keymap[code // 8] >> (code % 8) & 1:
                down.add(key)
        return down

    def focus(self, window_id: int) -> None:
        window = self.display.create_resource_object("window", window_id)
        window.set_input_focus(X.RevertToParent, X.CurrentTime)
        self.display.sync()

    def tap(self, key: str, hold: float = 0.03) -> None:
        code = self.display.keysym_to_keycode(XK.string_to_keysym(key))
        self._xtest.fake_input(self.display, X.KeyPress, code)
        self.display.sync()
        time.sleep(hold)
        self._xtest.fake_input(self.display, X.KeyRelease, code)
        self.display.sync()


def restart(window: SimWindowProcess) -> dict[str, Any]:
    """Put the car back on the grid with the window's reset key; the first row after that."""
    before = window.last()
    window.focus()
    with XConnection(window.display) as conn:
        conn.tap("Escape")
    return window.wait_for(lambda r: r["resets"] > before["resets"] and r["speed"] == 0.0)


def heading_change(start: dict[str, Any], end: dict[str, Any]) -> float:
    """end − start heading in (−π, π]."""
    import math

    return math.remainder(end["heading"] - start["heading"], math.tau)
