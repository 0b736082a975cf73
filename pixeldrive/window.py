"""`pixeldrive window`: the built-in sim as a game in a real X11 window, read from the keyboard.

The car advances in real time at a fixed physics rate whatever the drawing rate, the keys held
down are read from the window's own key events (as any game reads them), and the ground truth
can be written as JSON lines so a test or a benchmark can check what the car really did. Seen
from outside it is just a window with a title, pixels and keyboard focus: the screen agent
captures and drives it exactly as it would any other game.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from .sim import CAMERAS, Camera, CameraSpec, RaceSim, get_scene

if TYPE_CHECKING:
    from pixeldrive.capture import MatchMode

DEFAULT_TITLE = "pixeldrive"
# Catching up after a stall is capped: beyond this many physics steps the sim time slips
# instead, so a long pause (a debugger, a swapped-out process) does not replay as a jump.
_MAX_CATCH_UP = 10


@dataclass
class WindowConfig:
    """Settings of one sim window; `keys` maps left/right/accel/brake to X keysym names."""

    title: str = DEFAULT_TITLE
    size: tuple[int, int] = (640, 480)
    position: tuple[int, int] = (0, 0)
    camera: str = "chase"
    track_seed: int | str = 0
    difficulty: str = "normal"
    fps: float = 30.0
    physics_hz: float = 50.0
    keys: dict[str, str] = field(default_factory=lambda: {
        "left": "Left", "right": "Right", "accel": "Up", "brake": "Down"})
    reset_key: str = "Escape"
    truth_log: str | None = None  # a path, or "-" for stdout
    max_seconds: float | None = None

    def __post_init__(self) -> None:
        w, h = self.size
        if w < 16 or h < 16:
            raise ValueError(f"--size must be at least 16x16 pixels, got {w}x{h}")
        if self.camera not in CAMERAS:
            raise ValueError(f"--camera must be one of {', '.join(CAMERAS)}, got {self.camera!r}")
        if not 0 < self.fps <= 240:
            raise ValueError(f"--fps must be in (0, 240], got {self.fps}")
        if not 1 <= self.physics_hz <= 1000:
            raise ValueError(f"--physics-hz must be in [1, 1000], got {self.physics_hz}")
        if self.max_seconds is not None and not self.max_seconds > 0:
            raise ValueError(f"--max-seconds must be positive, got {self.max_seconds}")
        names = list(self.keys.values()) + [self.reset_key]
        if set(self.keys) != {"left", "right", "accel", "brake"} or len(set(names)) != 5:
            raise ValueError(f"keys must bind left, right, accel and brake, and the reset key, "
                             f"to five different keys; got {self.keys}, reset {self.reset_key!r}")


def parse_size(text: str) -> tuple[int, int]:
    """`"640x480"` → (640, 480)."""
    w, sep, h = text.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit():
        raise ValueError(f"a size is WIDTHxHEIGHT, e.g. 640x480; got {text!r}")
    return int(w), int(h)


def ppm_bytes(rgb: np.ndarray) -> bytes:
    """An RGB uint8 image as binary PPM, which Tk's PhotoImage reads without PIL."""
    h, w = rgb.shape[:2]
    return b"P6 %d %d 255\n" % (w, h) + np.ascontiguousarray(rgb).tobytes()


class SimWindow:
    """The sim in a Tk window. `run()` blocks until the window is closed or time runs out."""

    def __init__(self, cfg: WindowConfig) -> None:
        import tkinter

        self.cfg = cfg
        scene = get_scene(cfg.track_seed, cfg.difficulty, colour=True)
        self.sim = RaceSim(scene.track, physics_dt=1.0 / cfg.physics_hz, substeps=1)
        w, h = cfg.size
        self.camera = Camera(CameraSpec.preset(cfg.camera), w, h, channels=3)
        self.camera.set_texture(scene.texture, scene.rgb_pyramid)
        self._frame = np.empty((h, w, 3), np.uint8)
        self._action_of = {name: action for action, name in cfg.keys.items()}
        self.held: set[str] = set()
        self._released_at: dict[str, int] = {}
        self.resets = 0
        self.frames = 0
        self.ticks = 0
        self._stop_reason: str | None = None
        self._log: IO[str] | None = None

        try:
            self.root = tkinter.Tk()
        except tkinter.TclError as exc:
            from pixeldrive.capture import NoDisplayError

            raise NoDisplayError(f"cannot open a window on DISPLAY="
                                 f"{os.environ.get('DISPLAY')!r}: {exc}") from None
        root = self.root
        root.title(cfg.title)
        root.geometry(f"{w}x{h}+{cfg.position[0]}+{cfg.position[1]}")
        root.resizable(False, False)
        root.configure(background="black")
        self.photo = tkinter.PhotoImage(width=w, height=h)
        label = tkinter.Label(root, image=self.photo, borderwidth=0, highlightthickness=0)
        label.place(x=0, y=0, width=w, height=h)
        root.bind("<KeyPress>", self._on_press)
        root.bind("<KeyRelease>", self._on_release)
        # A window that loses focus never sees the key-up of a key held at that moment.
        root.bind("<FocusOut>", lambda _e: root.after_idle(self._focus_check))
        root.protocol("WM_DELETE_WINDOW", lambda: self.stop("closed"))

    # -- keyboard ---------------------------------------------------------------------------
    def _on_press(self, event: Any) -> None:
        if event.keysym == self.cfg.reset_key:
            self.reset()
            return
        action = self._action_of.get(event.keysym)
        if action is not None:
            self.held.add(action)
            self._released_at.pop(action, None)

    def _on_release(self, event: Any) -> None:
        action = self._action_of.get(event.keysym)
        if action is None:
            return
        # X auto-repeat sends a release and a press with the same timestamp while a key stays
        # down; the release only counts if no such press follows before the queue drains.
        self._released_at[action] = event.time
        self.root.after_idle(self._commit_release, action, event.time)

    def _commit_release(self, action: str, stamp: int) -> None:
        if self._released_at.get(action) == stamp:
            del self._released_at[action]
            self.held.discard(action)

    def _focus_check(self) -> None:
        # Focus moving between this window's own widgets is not losing it.
        if self.root.focus_get() is None:
            self.held.clear()

    def controls(self) -> tuple[float, float, float]:
        """(steer, accel, brake) in the Controls convention (-1 = full left) from held keys."""
        steer = (-1.0 if "left" in self.held else 0.0) + (1.0 if "right" in self.held else 0.0)
        return steer, float("accel" in self.held), float("brake" in self.held)

    # -- the game ---------------------------------------------------------------------------
    def reset(self) -> None:
        self.sim.reset()
        self.resets += 1
        self._write({"event": "reset", "t": self._now(), "resets": self.resets})

    def stop(self, reason: str) -> None:
        if self._stop_reason is None:
            self._stop_reason = reason

    def _now(self) -> float:
        return time.monotonic() - self._t0

    def _step(self) -> None:
        steer, accel, brake = self.controls()
        self.sim.step(steer, accel, brake)
        self.ticks += 1
        if self._log is not None:
            truth, car = self.sim.truth(), self.sim.car
            self._write({
                "event": "tick", "t": round(self._now(), 4), "tick": self.ticks,
                "sim_time": round(self.sim.time, 4), "speed": car.speed, "angle": truth.angle,
                "heading": car.heading, "x": car.x, "y": car.y, "track_pos": truth.track_pos,
                "progress": truth.progress, "lap": truth.lap, "distance": truth.distance,
                "off_track": truth.off_track, "keys": sorted(self.held), "steer": steer,
                "accel": accel, "brake": brake, "resets": self.resets, "frames": self.frames})

    def _draw(self) -> None:
        car = self.sim.car
        self.camera.render(car.x, car.y, car.heading, out=self._frame)
        self.photo.configure(data=ppm_bytes(self._frame), format="PPM")
        self.frames += 1

    def _write(self, row: dict[str, Any]) -> None:
        if self._log is not None:
            self._log.write(json.dumps(row) + "\n")
            self._log.flush()

    def _tick(self) -> None:
        if self._stop_reason is not None:
            self.root.quit()
            return
        now = time.monotonic()
        cfg = self.cfg
        if cfg.max_seconds is not None and now - self._t0 >= cfg.max_seconds:
            self.stop("max_seconds")
        due = math.floor((now - self._t_physics) * cfg.physics_hz)
        if due > _MAX_CATCH_UP:
            self._t_physics += (due - _MAX_CATCH_UP) / cfg.physics_hz
            due = _MAX_CATCH_UP
        for _ in range(max(due, 0)):
            self._step()
            self._t_physics += 1.0 / cfg.physics_hz
        if now >= self._t_draw:
            self._draw()
            self._t_draw = max(self._t_draw + 1.0 / cfg.fps, now)
        next_due = min(self._t_physics + 1.0 / cfg.physics_hz, self._t_draw)
        self.root.after(max(1, int((next_due - time.monotonic()) * 1000)), self._tick)

    def run(self) -> str:
        """Show the window and drive until it is closed; returns why it stopped."""
        cfg = self.cfg
        if cfg.truth_log == "-":
            self._log = sys.stdout
        elif cfg.truth_log:
            self._log = open(cfg.truth_log, "w", buffering=1)
        previous = {sig: signal.signal(sig, lambda *_: self.stop("signal"))
                    for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            self._t0 = time.monotonic()
            self._draw()
            self.root.wait_visibility()
            self.root.focus_force()
            self.root.update()
            self._t_physics = self._t_draw = time.monotonic()
            w, h = cfg.size
            self._write({"event": "start", "t": self._now(), "title": cfg.title,
                         "window": int(self.root.wm_frame(), 16), "size": [w, h],
                         "camera": cfg.camera, "track_seed": cfg.track_seed,
                         "physics_hz": cfg.physics_hz, "fps": cfg.fps, "pid": os.getpid()})
            self.root.after(1, self._tick)
            self.root.mainloop()
            reason = self._stop_reason or "closed"
            self._write({"event": "stop", "t": self._now(), "reason": reason,
                         "ticks": self.ticks, "frames": self.frames})
            return reason
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            try:
                self.root.destroy()
            except Exception:
                pass  # already destroyed by the window manager
            if self._log is not None and self._log is not sys.stdout:
                self._log.close()


def read_truth(path: str | os.PathLike, event: str | None = "tick") -> list[dict[str, Any]]:
    """The rows of a truth log (only `event` rows unless None); a torn last line is skipped."""
    rows = []
    for line in Path(path).read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # the writer may be halfway through its newest line
        if event is None or row.get("event") == event:
            rows.append(row)
    return rows


def window_command(args: Sequence[str] = ()) -> list[str]:
    """The argv that runs `pixeldrive window ARGS` with this interpreter."""
    return [sys.executable, "-m", "pixeldrive", "window", *args]


def launch_window(args: Sequence[str], title: str, display: str | None = None,
                  timeout: float = 20.0, match: MatchMode = "exact",
                  stderr: IO[bytes] | int | None = subprocess.PIPE) -> subprocess.Popen:
    """Start `pixeldrive window ARGS --title TITLE` and return once its window is on screen."""
    env = dict(os.environ)
    if display is not None:
        env["DISPLAY"] = display
    proc = subprocess.Popen(window_command([*args, "--title", title]), env=env,
                            stdout=subprocess.DEVNULL, stderr=stderr)
    try:
        wait_for_window(title, display, timeout, match, proc)
    except BaseException:
        stop_process(proc)
        raise
    return proc


def wait_for_window(title: str, display: str | None = None, timeout: float = 20.0,
                    match: MatchMode = "exact", proc: subprocess.Popen | None = None) -> Any:
    """Poll until a window with `title` is viewable; fail early if `proc` exits first."""
    from pixeldrive.capture import WindowNotFoundError, find_window

    deadline = time.monotonic() + timeout
    while True:
        if proc is not None and proc.poll() is not None:
            err = proc.stderr.read().decode(errors="replace").strip() if proc.stderr else ""
            raise RuntimeError(f"the game exited (status {proc.returncode}) before its window "
                               f"{title!r} appeared" + (f":\n{err}" if err else ""))
        try:
            return find_window(title, display, match)
        except WindowNotFoundError:
            if time.monotonic() >= deadline:
                raise
        time.sleep(0.05)


def stop_process(proc: subprocess.Popen, timeout: float = 5.0) -> None:
    """SIGTERM, then SIGKILL if it does not exit within `timeout`."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=timeout)
    for stream in (proc.stdin, proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()
