"""Error classes of the capture package.

Every error raised on purpose by ``capture`` derives from :class:`CaptureError`, so a driver loop
can catch one class to stop an episode cleanly while still showing the specific message.
"""

from __future__ import annotations


class CaptureError(Exception):
    """Base class of every capture error."""


class NoDisplayError(CaptureError):
    """No X display is configured, or the configured one cannot be opened."""


class VirtualDisplayError(CaptureError):
    """A virtual X server (Xvfb/Xephyr) is missing or failed to start."""


class RegionError(CaptureError, ValueError):
    """A region string or value is malformed."""


class RegionOutsideScreenError(RegionError):
    """A capture region does not fit on the screen."""


class WindowNotFoundError(CaptureError):
    """No window title matches the requested one."""


class WindowClosedError(CaptureError):
    """A window that was being captured no longer exists."""


class WindowHiddenError(WindowClosedError):
    """A window still exists but is not viewable (unmapped or minimised).

    It derives from :class:`WindowClosedError` because, to a capture loop, both mean the same
    thing: the pixels on screen no longer come from the game.
    """


class XlibMissingError(CaptureError, ImportError):
    """python-xlib, needed for window lookup, is not installed."""
