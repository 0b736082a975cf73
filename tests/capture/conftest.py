"""Fixtures for the capture tests: a private Xvfb display and Tk windows with known pixels."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator

import pytest
from capture_testlib import SCREEN, TkWindow
from pixeldrive.capture import VirtualDisplay


@pytest.fixture(scope="module")
def vdisplay() -> Iterator[VirtualDisplay]:
    with VirtualDisplay(size=SCREEN) as display:
        yield display


_titles = itertools.count()


@pytest.fixture
def tk_window(vdisplay: VirtualDisplay) -> Iterator[Callable[..., TkWindow]]:
    """Factory: ``tk_window(title=None, x=40, y=30)`` opens a window, closed after the test."""
    opened: list[TkWindow] = []

    def open_window(title: str | None = None, x: int = 40, y: int = 30) -> TkWindow:
        # A fresh title per window keeps a test from finding a window another one left behind.
        name = title if title is not None else f"Pixeldrive Test Track {next(_titles)}"
        window = TkWindow(vdisplay.name, name, x, y)
        opened.append(window)
        return window

    yield open_window
    for window in opened:
        window.close()
