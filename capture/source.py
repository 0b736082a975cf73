"""What a screen env reads a game's frames from: `FrameSource`, and the `Frame` it returns.

`ScreenCapture` (a window or a fixed region of an X11 screen) is one; a capture on another
platform, a video file or a test's synthetic frames plug in the same way, without the env
knowing which.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from .region import Region

if TYPE_CHECKING:
    from .x11 import WindowInfo


# eq=False: comparing frames field by field would compare arrays, whose truth is ambiguous.
@dataclass(frozen=True, eq=False)
class Frame:
    """One captured frame.

    ``image`` is HxWx3 uint8 RGB, C-contiguous. ``timestamp`` is ``time.monotonic()`` when the
    grab was issued, ``index`` counts grabs from 0 and ``region`` is the rectangle read (on the
    screen, for a screen capture). ``duplicate`` is True when the pixels are identical to the
    previous grab of the same region, which is what a game rendering slower than we grab looks
    like; a caller can skip such frames or call :meth:`ScreenCapture.wait_next`.
    """

    image: np.ndarray
    timestamp: float
    index: int
    duplicate: bool
    region: Region


@runtime_checkable
class FrameSource(Protocol):
    """Hands out a game's frames: `grab()` the next one (waiting for it if need be), `close()`
    when done. A grab that can no longer see the game raises `CaptureError`
    (`WindowClosedError` once the game's window is gone), which ends the episode."""

    def grab(self) -> Frame: ...

    def close(self) -> None: ...


@runtime_checkable
class WindowSource(FrameSource, Protocol):
    """A `FrameSource` that follows a window, which can get the keyboard focus and close."""

    @property
    def window(self) -> WindowInfo | None:
        """The window followed, as last resolved; None when reading a fixed region."""
        ...

    def refresh_window(self) -> Region:
        """Re-read where the window is; `WindowClosedError` once it is gone."""
        ...
