"""Grab frames of a screen region or a window's client area with mss, at a steady rate."""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass
from types import TracebackType
from typing import Any

import numpy as np

from .display import require_display, x_connection_error
from .errors import CaptureError, WindowClosedError
from .region import Region
from .source import Frame
from .x11 import MatchMode, WindowInfo, X11Connection

# A grab asked for later than its slot by more than this fraction of the period counts as an
# overrun; smaller slips are scheduler noise, not a caller that is too slow for the target rate.
_OVERRUN_TOLERANCE = 0.1
# Timestamps kept for the achieved-rate estimate: a few seconds at game frame rates.
_RATE_WINDOW = 120


@dataclass(frozen=True)
class CaptureStats:
    """Counters of a :class:`ScreenCapture` since it was opened."""

    frames: int
    duplicates: int
    overruns: int
    target_fps: float | None
    achieved_fps: float | None
    mean_grab_ms: float


def bgra_to_rgb(raw: bytes | bytearray, width: int, height: int) -> np.ndarray:
    """Convert mss's packed BGRA bytes into a new C-contiguous HxWx3 RGB array."""
    bgra = np.frombuffer(raw, dtype=np.uint8).reshape(height, width, 4)
    rgb = np.empty((height, width, 3), dtype=np.uint8)
    # One strided copy per channel: several times faster than a reversed-slice copy or fancy
    # indexing, and unlike fancy indexing the result is C-contiguous.
    rgb[:, :, 0] = bgra[:, :, 2]
    rgb[:, :, 1] = bgra[:, :, 1]
    rgb[:, :, 2] = bgra[:, :, 0]
    return rgb


class ScreenCapture:
    """Capture a screen region, or the client area of a window found by title: the X11
    `FrameSource` (a `WindowSource` when it follows a window).

    ``region`` is a :class:`Region` or a string for :meth:`Region.parse` (``"x,y,w,h"``,
    ``"monitor:N"``); without ``window`` it is in screen coordinates and defaults to the first
    monitor. With ``window`` (a title, matched per ``match``) the capture follows that window's
    client area, and ``region``, if given, crops it in client coordinates (e.g. to leave out a
    HUD). The window's position is re-resolved every ``refresh_every`` grabs and whenever a grab
    fails, and :class:`WindowClosedError` is raised once the window is gone.

    With ``fps``, :meth:`grab` sleeps so consecutive grabs start ``1/fps`` apart.

    mss and Xlib connections are not thread-safe, so each thread that grabs gets its own pair;
    frame counters and duplicate detection are shared.
    """

    def __init__(
        self,
        region: Region | str | None = None,
        window: str | None = None,
        display: str | None = None,
        fps: float | None = None,
        *,
        match: MatchMode = "substring",
        refresh_every: int = 10,
        poll_interval: float = 0.002,
    ) -> None:
        if fps is not None and not fps > 0:
            raise ValueError(f"fps must be positive, got {fps!r}")
        if refresh_every < 1:
            raise ValueError(f"refresh_every must be >= 1, got {refresh_every!r}")
        self.display: str = require_display(display)
        self.target_fps = float(fps) if fps is not None else None
        self.refresh_every = int(refresh_every)
        self.poll_interval = float(poll_interval)
        self._period = 1.0 / fps if fps is not None else None

        self._local = threading.local()
        self._lock = threading.Lock()
        self._pace_lock = threading.Lock()
        self._connections: list[Any] = []
        self._closed = False

        self._count = 0
        self._duplicates = 0
        self._overruns = 0
        self._grab_seconds = 0.0
        self._stamps: deque[float] = deque(maxlen=_RATE_WINDOW)
        self._next_due: float | None = None
        self._prev_raw: bytes | bytearray | None = None
        self._prev_area: Region | None = None
        self._since_refresh = 0
        self._window: WindowInfo | None = None
        self._crop: Region | None = None
        self._area = Region(0, 0, 1, 1)

        try:
            monitors = self._sct().monitors
            self.screen = Region.from_monitor(monitors[0])
            if window is not None:
                self._window = self._x11().find_window(window, match)
                if region is not None:
                    self._crop = (
                        Region.parse(region, monitors) if isinstance(region, str) else region
                    )
                self._area = self._window_area(self._window.region)
            else:
                if region is None:
                    area = Region.from_monitor(monitors[1] if len(monitors) > 1 else monitors[0])
                elif isinstance(region, str):
                    area = Region.parse(region, monitors)
                else:
                    area = region
                self._area = area.check_within(self.screen)
        except BaseException:
            self.close()
            raise

    # -- per-thread connections -------------------------------------------------------------

    def _sct(self) -> Any:
        sct = getattr(self._local, "sct", None)
        if sct is None:
            self._check_open()
            import mss

            try:
                sct = mss.MSS(display=self.display)
            except mss.ScreenShotError as exc:
                raise x_connection_error(self.display, exc) from exc
            self._local.sct = sct
            with self._lock:
                self._connections.append(sct)
        return sct

    def _x11(self) -> X11Connection:
        conn = getattr(self._local, "x11", None)
        if conn is None:
            self._check_open()
            conn = X11Connection(self.display)
            self._local.x11 = conn
            with self._lock:
                self._connections.append(conn)
        return conn

    # -- geometry ---------------------------------------------------------------------------

    @property
    def region(self) -> Region:
        """The screen rectangle the next grab reads (a window's area as last resolved)."""
        return self._area

    @property
    def window(self) -> WindowInfo | None:
        """The window being followed, with its region as last resolved; None for a region."""
        return self._window

    def _window_area(self, client: Region) -> Region:
        assert self._window is not None
        title = self._window.title
        if self._crop is not None:
            self._crop.check_within(
                Region(0, 0, client.width, client.height),
                what="crop region",
                where=f"the client area of window {title!r}",
            )
            client = self._crop.offset(client.left, client.top)
        # Only what is on screen can be read: a window dragged partly off screen cannot be
        # captured whole, and grabbing a clipped part would silently change the frame size.
        return client.check_within(self.screen, what=f"window {title!r} client area")

    def refresh_window(self) -> Region:
        """Re-read where the window is now; :class:`WindowClosedError` if it is gone."""
        if self._window is None:
            return self._area
        try:
            client = self._x11().window_region(self._window.id)
        except WindowClosedError as exc:
            raise WindowClosedError(
                f"Window {self._window.title!r} was closed or hidden during capture "
                f"(after {self._count} frames): {exc}"
            ) from exc
        self._window = WindowInfo(self._window.id, self._window.title, client)
        self._area = self._window_area(client)
        self._since_refresh = 0
        return self._area

    # -- grabbing ---------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise CaptureError("ScreenCapture is closed")

    def _pace(self) -> float:
        """Sleep until the next slot is due; return the time the grab starts."""
        if self._period is None:
            return time.monotonic()
        with self._pace_lock:
            now = time.monotonic()
            due = now if self._next_due is None else self._next_due
            wait = due - now
            if wait > 0:
                time.sleep(wait)
                now = time.monotonic()
            elif -wait > self._period * _OVERRUN_TOLERANCE:
                with self._lock:
                    self._overruns += 1
            # The next slot counts from when this grab really starts, not from its ideal slot:
            # an oversleep then costs a little average rate instead of squeezing the next frame
            # closer, so a controller never sees two frames less than 1/fps apart. After an
            # overrun this also restarts the schedule instead of bursting to catch up.
            self._next_due = now + self._period
            return now

    def _grab_raw(self) -> tuple[bytearray, Region]:
        import mss

        sct = self._sct()
        if self._window is not None and self._since_refresh >= self.refresh_every:
            self.refresh_window()
        self._since_refresh += 1
        area = self._area
        try:
            shot = sct.grab(area.as_monitor())
        except mss.ScreenShotError as first:
            if self._window is None:
                raise CaptureError(f"Grabbing region {area.describe()} failed: {first}") from first
            # The usual cause is a window that moved or closed since we last looked.
            area = self.refresh_window()
            try:
                shot = sct.grab(area.as_monitor())
            except mss.ScreenShotError as exc:
                raise CaptureError(
                    f"Grabbing window {self._window.title!r} at {area.describe()} failed: {exc}"
                ) from exc
        return shot.raw, area

    def grab(self) -> Frame:
        """Grab one frame, first sleeping as needed to keep to the target ``fps``."""
        self._check_open()
        start = self._pace()
        raw, area = self._grab_raw()
        image = bgra_to_rgb(raw, area.width, area.height)
        elapsed = time.monotonic() - start
        with self._lock:
            index = self._count
            self._count += 1
            # bytearray equality is a memcmp, far cheaper than hashing or comparing arrays.
            duplicate = area == self._prev_area and raw == self._prev_raw
            self._prev_raw, self._prev_area = raw, area
            self._duplicates += duplicate
            self._grab_seconds += elapsed
            self._stamps.append(start)
        return Frame(image=image, timestamp=start, index=index, duplicate=duplicate, region=area)

    def wait_next(self, timeout: float) -> Frame:
        """Grab until a frame differs from the previous grab, or ``timeout`` seconds pass.

        On timeout the last (duplicate) frame is returned; check ``frame.duplicate``.
        """
        deadline = time.monotonic() + timeout
        frame = self.grab()
        while frame.duplicate:
            now = time.monotonic()
            if now >= deadline:
                break
            if self._period is None:
                time.sleep(min(self.poll_interval, deadline - now))
            elif self._next_due is not None and self._next_due > deadline:
                break  # the next paced slot comes after the deadline
            frame = self.grab()
        return frame

    # -- statistics -------------------------------------------------------------------------

    @property
    def achieved_fps(self) -> float | None:
        """Grab rate over the last grabs (up to 120); None before two grabs."""
        with self._lock:
            if len(self._stamps) < 2:
                return None
            span = self._stamps[-1] - self._stamps[0]
            return (len(self._stamps) - 1) / span if span > 0 else None

    @property
    def overruns(self) -> int:
        """Grabs that started late because the caller took longer than ``1/fps``."""
        return self._overruns

    def stats(self) -> CaptureStats:
        """A snapshot of the frame, duplicate and overrun counters and the rates."""
        achieved = self.achieved_fps
        with self._lock:
            return CaptureStats(
                frames=self._count,
                duplicates=self._duplicates,
                overruns=self._overruns,
                target_fps=self.target_fps,
                achieved_fps=achieved,
                mean_grab_ms=1000.0 * self._grab_seconds / self._count if self._count else 0.0,
            )

    # -- lifetime ---------------------------------------------------------------------------

    def close(self) -> None:
        """Close every connection this capture opened, in any thread; safe to call twice."""
        with self._lock:
            self._closed = True
            connections, self._connections = self._connections, []
        for conn in connections:
            try:
                conn.close()
            except Exception:
                pass  # a failure to close must not mask the error that led here

    def __enter__(self) -> ScreenCapture:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        what = f"window {self._window.title!r}" if self._window is not None else "region"
        fps = f", fps={self.target_fps:g}" if self.target_fps is not None else ""
        return f"ScreenCapture({what} {self._area}, display={self.display!r}{fps})"
