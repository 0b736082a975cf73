"""Find X11 windows by title and locate their client area on screen (python-xlib)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Literal, get_args

from .display import require_display, resolve_display_name, x_connection_error
from .errors import (
    NoDisplayError,
    WindowClosedError,
    WindowHiddenError,
    WindowNotFoundError,
    XlibMissingError,
)
from .region import Region

MatchMode = Literal["substring", "exact", "regex"]
MATCH_MODES: tuple[str, ...] = get_args(MatchMode)

# Enough titles to recognise the intended window without flooding a terminal.
_MAX_TITLES_IN_ERROR = 40


@dataclass(frozen=True)
class WindowInfo:
    """A top-level window: X id, title and client area in root (screen) coordinates."""

    id: int
    title: str
    region: Region


def _xlib() -> Any:
    try:
        import Xlib.display
        import Xlib.error
        import Xlib.X
        import Xlib.Xatom
    except ImportError as exc:
        raise XlibMissingError(
            "Capturing a window by title needs python-xlib, which is not installed: "
            "pip install 'pixeldrive[x11]'"
        ) from exc
    return Xlib


class X11Connection:
    """One python-xlib connection to an X display.

    Xlib connections are not thread-safe: use one per thread. The module-level functions open a
    short-lived connection per call; a capture loop keeps one of these open instead, because
    connecting costs far more than the few requests needed to re-resolve a window.
    """

    def __init__(self, display: str | None = None) -> None:
        xlib = _xlib()
        name = resolve_display_name(display)
        if name is None:
            require_display(None)  # raises NoDisplayError explaining how to get a display
        self.name: str = str(name)
        self._err = xlib.error
        self._X = xlib.X
        try:
            self._display = xlib.display.Display(self.name)
        except (xlib.error.DisplayError, xlib.error.ConnectionClosedError, OSError) as exc:
            raise x_connection_error(self.name, exc) from exc
        self._root = self._display.screen().root
        self._net_wm_name = self._display.get_atom("_NET_WM_NAME")
        self._utf8 = self._display.get_atom("UTF8_STRING")
        self._wm_name = xlib.Xatom.WM_NAME
        self._gone = (xlib.error.BadWindow, xlib.error.BadDrawable)

    def close(self) -> None:
        """Close the connection; safe to call twice."""
        display, self._display = self._display, None
        if display is not None:
            try:
                display.close()
            except self._err.ConnectionClosedError:
                pass

    def __enter__(self) -> X11Connection:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _lost(self, exc: BaseException) -> NoDisplayError:
        return NoDisplayError(f"Lost the connection to X display {self.name!r}: {exc}")

    def window_title(self, window: Any) -> str | None:
        """The window's title (``_NET_WM_NAME``, else ``WM_NAME``), or None if it has none."""
        title = window.get_full_text_property(self._net_wm_name, self._utf8)
        if not title:
            title = window.get_full_text_property(self._wm_name, self._X.AnyPropertyType)
        if isinstance(title, bytes):
            # COMPOUND_TEXT titles come back undecoded; latin-1 keeps ASCII readable.
            title = title.decode("latin-1", errors="replace")
        return title or None

    def list_windows(self) -> list[WindowInfo]:
        """Viewable windows that have a title, roughly bottom to top of the stacking order."""
        found = []
        try:
            for window in self._iter_tree_order():
                try:
                    title = self.window_title(window)
                    if title is None:
                        continue
                    region = self._region(window)
                except self._gone:
                    continue  # closed while we walked the tree
                except WindowHiddenError:
                    continue
                found.append(WindowInfo(int(window.id), title, region))
        except self._err.ConnectionClosedError as exc:
            raise self._lost(exc) from exc
        return found

    def _iter_tree_order(self) -> Iterator[Any]:
        # query_tree lists children bottom to top, so a pre-order walk keeps stacking order.
        def visit(window: Any) -> Iterator[Any]:
            try:
                children = window.query_tree().children
            except self._gone:
                return
            for child in children:
                yield child
                yield from visit(child)

        return visit(self._root)

    def find_window(self, title: str, match: MatchMode = "substring") -> WindowInfo:
        """The best-matching viewable window, or :class:`WindowNotFoundError` listing titles.

        Among several matches a title equal to ``title`` wins, then the topmost window, which
        is the one the user most likely has in front.
        """
        windows = self.list_windows()
        matches = _matcher(title, match)
        hits = [w for w in windows if matches(w.title)]
        if not hits:
            raise WindowNotFoundError(_not_found_message(title, match, self.name, windows))
        exact = [w for w in hits if w.title == title]
        return (exact or hits)[-1]

    def window_region(self, window_id: int) -> Region:
        """The window's client area in root coordinates, as it is now."""
        window = self._display.create_resource_object("window", int(window_id))
        try:
            return self._region(window)
        except self._gone as exc:
            raise WindowClosedError(
                f"Window 0x{int(window_id):x} no longer exists on display {self.name!r} "
                f"(it was closed)"
            ) from exc
        except self._err.ConnectionClosedError as exc:
            raise self._lost(exc) from exc

    def _region(self, window: Any) -> Region:
        attrs = window.get_attributes()
        if attrs.map_state != self._X.IsViewable:
            raise WindowHiddenError(
                f"Window 0x{int(window.id):x} on display {self.name!r} is not viewable "
                f"(unmapped or minimised), so its pixels are not on screen"
            )
        geometry = window.get_geometry()
        # (0, 0) of a window is inside its border, so this is the client area's corner even
        # when a window manager has reparented the window into a decorated frame.
        origin = self._root.translate_coords(window, 0, 0)
        return Region(int(origin.x), int(origin.y), int(geometry.width), int(geometry.height))


def _matcher(title: str, match: str) -> Any:
    if match == "substring":
        needle = title.casefold()
        return lambda candidate: needle in candidate.casefold()
    if match == "exact":
        return lambda candidate: candidate == title
    if match == "regex":
        try:
            pattern = re.compile(title)
        except re.error as exc:
            raise ValueError(f"Invalid window title regex {title!r}: {exc}") from exc
        return lambda candidate: pattern.search(candidate) is not None
    raise ValueError(f"Unknown title match mode {match!r}; use one of {', '.join(MATCH_MODES)}")


def _not_found_message(title: str, match: str, display: str, windows: list[WindowInfo]) -> str:
    how = {
        "substring": "as a case-insensitive substring",
        "exact": "exactly",
        "regex": "as a regex",
    }[match]
    head = f"No window on display {display!r} has a title matching {title!r} {how}"
    if not windows:
        return f"{head}; there are no viewable windows with a title."
    titles = sorted({w.title for w in windows})
    shown = ", ".join(repr(t) for t in titles[:_MAX_TITLES_IN_ERROR])
    hidden = len(titles) - _MAX_TITLES_IN_ERROR
    more = f" and {hidden} more" if hidden > 0 else ""
    return f"{head}. Windows that exist: {shown}{more}."


def list_windows(display: str | None = None) -> list[WindowInfo]:
    """Viewable titled windows on ``display`` (default ``$DISPLAY``)."""
    with X11Connection(display) as conn:
        return conn.list_windows()


def find_window(
    title: str, display: str | None = None, match: MatchMode = "substring"
) -> WindowInfo:
    """The window whose title matches ``title``; :class:`WindowNotFoundError` lists the others.

    ``match`` is ``"substring"`` (case-insensitive, the default), ``"exact"`` or ``"regex"``
    (``re.search``).
    """
    with X11Connection(display) as conn:
        return conn.find_window(title, match)


def window_region(window_id: int, display: str | None = None) -> Region:
    """Where the window's client area is now; :class:`WindowClosedError` if it is gone."""
    with X11Connection(display) as conn:
        return conn.window_region(window_id)
