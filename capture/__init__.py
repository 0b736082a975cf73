"""Screen capture for pixeldrive: grab a screen region or a game window as RGB frames.

Everything here works on X11 (a real display or a headless Xvfb started with
:class:`VirtualDisplay`). Window lookup by title (``x11.py``) needs python-xlib
(``pip install 'pixeldrive[x11]'``), imported only when a window is asked for.
:class:`ScreenCapture` is one :class:`FrameSource` (``source.py``); a screen env reads any.
"""

from .display import VirtualDisplay, display_available, require_display
from .errors import (
    CaptureError,
    NoDisplayError,
    RegionError,
    RegionOutsideScreenError,
    VirtualDisplayError,
    WindowClosedError,
    WindowHiddenError,
    WindowNotFoundError,
    XlibMissingError,
)
from .region import Region, list_monitors, screen_region
from .screen import CaptureStats, ScreenCapture, bgra_to_rgb
from .source import Frame, FrameSource, WindowSource
from .x11 import (
    MATCH_MODES,
    MatchMode,
    WindowInfo,
    X11Connection,
    find_window,
    list_windows,
    window_region,
)

__all__ = [
    "MATCH_MODES",
    "CaptureError",
    "CaptureStats",
    "Frame",
    "FrameSource",
    "MatchMode",
    "NoDisplayError",
    "Region",
    "RegionError",
    "RegionOutsideScreenError",
    "ScreenCapture",
    "VirtualDisplay",
    "VirtualDisplayError",
    "WindowClosedError",
    "WindowHiddenError",
    "WindowInfo",
    "WindowNotFoundError",
    "WindowSource",
    "X11Connection",
    "XlibMissingError",
    "bgra_to_rgb",
    "display_available",
    "find_window",
    "list_monitors",
    "list_windows",
    "require_display",
    "screen_region",
    "window_region",
]
