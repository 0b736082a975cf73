"""Rectangular screen regions in root-window (screen) pixel coordinates."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from .errors import RegionError, RegionOutsideScreenError

_MONITOR_RE = re.compile(r"^\s*monitor\s*:\s*(\S*)\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class Region:
    """A rectangle of the screen: top-left corner and size, in pixels."""

    left: int
    top: int
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("left", "top", "width", "height"):
            value = getattr(self, name)
            # bool is an int subclass; Region(True, ...) is always a bug.
            if not isinstance(value, int) or isinstance(value, bool):
                raise RegionError(f"Region {name} must be an int, got {value!r}")
        if self.width <= 0 or self.height <= 0:
            raise RegionError(
                f"Region size must be positive, got {self.width}x{self.height} "
                f"at ({self.left}, {self.top})"
            )

    @property
    def right(self) -> int:
        """One past the last column."""
        return self.left + self.width

    @property
    def bottom(self) -> int:
        """One past the last row."""
        return self.top + self.height

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)``."""
        return (self.width, self.height)

    def as_monitor(self) -> dict[str, int]:
        """The dict form that ``mss.MSS.grab`` takes."""
        return {"left": self.left, "top": self.top, "width": self.width, "height": self.height}

    def offset(self, dx: int, dy: int) -> Region:
        """The same rectangle moved by ``(dx, dy)``."""
        return Region(self.left + dx, self.top + dy, self.width, self.height)

    def contains(self, other: Region) -> bool:
        """True when ``other`` lies entirely inside this region."""
        return (
            other.left >= self.left
            and other.top >= self.top
            and other.right <= self.right
            and other.bottom <= self.bottom
        )

    def check_within(
        self, screen: Region, what: str = "region", where: str = "the screen"
    ) -> Region:
        """Return self, or raise :class:`RegionOutsideScreenError` naming both rectangles.

        ``what`` names the thing being checked (e.g. a window's client area) and ``where`` the
        container, so the message tells the user which of their settings is wrong.
        """
        if screen.contains(self):
            return self
        problems = []
        if self.left < screen.left:
            problems.append(f"left edge {self.left} < {screen.left}")
        if self.top < screen.top:
            problems.append(f"top edge {self.top} < {screen.top}")
        if self.right > screen.right:
            problems.append(f"right edge {self.right} > {screen.right}")
        if self.bottom > screen.bottom:
            problems.append(f"bottom edge {self.bottom} > {screen.bottom}")
        raise RegionOutsideScreenError(
            f"{what} {self.describe()} lies outside {where} "
            f"{screen.width}x{screen.height}{_origin_suffix(screen)}: {', '.join(problems)}"
        )

    def describe(self) -> str:
        """Human-readable form that :meth:`parse` accepts back."""
        return (
            f"{self.left},{self.top},{self.width},{self.height} "
            f"({self.width}x{self.height} at x={self.left}, y={self.top})"
        )

    def __str__(self) -> str:
        return f"{self.left},{self.top},{self.width},{self.height}"

    @classmethod
    def from_monitor(cls, monitor: Mapping[str, int]) -> Region:
        """Build a region from an mss monitor dict."""
        return cls(
            int(monitor["left"]), int(monitor["top"]), int(monitor["width"]), int(monitor["height"])
        )

    @classmethod
    def parse(
        cls,
        spec: str,
        monitors: Sequence[Mapping[str, int]] | None = None,
        display: str | None = None,
    ) -> Region:
        """Parse ``"x,y,w,h"`` or ``"monitor:N"``.

        ``monitor:0`` is the whole screen (all monitors together) and ``monitor:1`` the first
        monitor, following mss numbering. Monitor specs are resolved against ``monitors`` (a list
        of mss monitor dicts) if given, otherwise by asking the X display ``display`` (or
        ``$DISPLAY``). Plain ``x,y,w,h`` specs never touch the display.
        """
        if not isinstance(spec, str):
            raise RegionError(f"Region spec must be a string, got {spec!r}")
        match = _MONITOR_RE.match(spec)
        if match:
            return cls._parse_monitor(spec, match.group(1), monitors, display)
        parts = [p.strip() for p in spec.split(",")]
        if len(parts) != 4:
            raise RegionError(
                f"Cannot parse region {spec!r}: expected 'x,y,w,h' (four integers, e.g. "
                f"'0,0,800,600') or 'monitor:N' (e.g. 'monitor:1', 'monitor:0' for all)"
            )
        try:
            left, top, width, height = (int(p) for p in parts)
        except ValueError:
            raise RegionError(
                f"Cannot parse region {spec!r}: x, y, w and h must be integers, e.g. '0,0,800,600'"
            ) from None
        return cls(left, top, width, height)

    @classmethod
    def _parse_monitor(
        cls,
        spec: str,
        index_text: str,
        monitors: Sequence[Mapping[str, int]] | None,
        display: str | None,
    ) -> Region:
        try:
            index = int(index_text)
        except ValueError:
            raise RegionError(
                f"Cannot parse region {spec!r}: the monitor number must be an integer, "
                f"e.g. 'monitor:1' (or 'monitor:0' for all monitors)"
            ) from None
        if monitors is None:
            monitors = list_monitors(display)
        if not 0 <= index < len(monitors):
            available = ", ".join(
                f"monitor:{i} = {Region.from_monitor(m)}" for i, m in enumerate(monitors)
            )
            raise RegionError(f"No monitor {index} for region {spec!r}; available: {available}")
        return cls.from_monitor(monitors[index])


def list_monitors(display: str | None = None) -> list[dict[str, int]]:
    """The mss monitor list of an X display: entry 0 is the whole screen, then each monitor."""
    from .display import require_display, x_connection_error

    name = require_display(display)
    import mss

    try:
        with mss.MSS(display=name) as sct:
            return [dict(m) for m in sct.monitors]
    except mss.ScreenShotError as exc:
        raise x_connection_error(name, exc) from exc


def screen_region(display: str | None = None) -> Region:
    """The whole screen of an X display as a region."""
    return Region.from_monitor(list_monitors(display)[0])


def _origin_suffix(screen: Region) -> str:
    if screen.left == 0 and screen.top == 0:
        return ""
    return f" at ({screen.left}, {screen.top})"
