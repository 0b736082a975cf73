"""Helpers for the capture tests: Tk windows with known pixels, run in subprocesses."""

from __future__ import annotations

import importlib.util
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np

# The project is not installed into the venv; the repo root makes `capture` importable.
_REPO_ROOT = str(Path(__file__).resolve().parents[2])
if _REPO_ROOT not in sys.path:
    sys.path.insert(0, _REPO_ROOT)

APP = Path(__file__).with_name("tk_window_app.py")
SCREEN = (800, 600)

_spec = importlib.util.spec_from_file_location("capture_tests_tk_window_app", APP)
assert _spec is not None and _spec.loader is not None
_app = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_app)

WIDTH: int = _app.WIDTH
HEIGHT: int = _app.HEIGHT


def hex_rgb(colour: str) -> tuple[int, int, int]:
    return (int(colour[1:3], 16), int(colour[3:5], 16), int(colour[5:7], 16))


def expected_window_image() -> np.ndarray:
    """What the Tk window's client area must look like, pixel for pixel (RGB)."""
    image = np.zeros((HEIGHT, WIDTH, 3), dtype=np.uint8)
    for x0, y0, x1, y1, colour in _app.RECTS:
        image[y0:y1, x0:x1] = hex_rgb(colour)
    return image


class TkWindow:
    """A Tk window in a subprocess, controlled over its stdin."""

    def __init__(self, display: str, title: str, x: int, y: int) -> None:
        self.title = title
        self.x, self.y = x, y
        self.proc = subprocess.Popen(
            [sys.executable, str(APP), title, str(x), str(y)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, "DISPLAY": display},
        )
        self._lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        ready = self._reply()
        assert ready.startswith("ready"), ready

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._lines.put(line.strip())
        self._lines.put("<eof>")

    def _reply(self, timeout: float = 10.0) -> str:
        try:
            return self._lines.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError(f"Tk window {self.title!r} did not answer") from None

    def send(self, command: str) -> None:
        """Run a command and wait until the window has drawn its result."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        assert self._reply() == "ok"

    def fill(self, colour: str) -> None:
        self.send(f"fill {colour}")

    def move(self, x: int, y: int) -> None:
        self.send(f"move {x} {y}")
        self.x, self.y = x, y

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=10)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.kill()
        for stream in (self.proc.stdin, self.proc.stdout):
            if stream is not None:
                stream.close()
