"""X display helpers: check that a display can be opened, and run a virtual one (Xvfb)."""

from __future__ import annotations

import os
import shutil
import signal
import time
from types import TracebackType
from typing import Any

from .errors import NoDisplayError, VirtualDisplayError

_START_XVFB_HINT = (
    "run with --headless to capture from a virtual display, or start Xvfb yourself: "
    "'apt-get install xvfb', then 'Xvfb :99 -screen 0 800x600x24 &' and 'export DISPLAY=:99'"
)

# mss reads pixels as 32-bit BGRx words; other depths cannot be captured.
_CAPTURABLE_DEPTHS = (24, 32)
# Seconds to wait for the X server to exit on SIGTERM before pyvirtualdisplay kills it.
_STOP_TIMEOUT = 2.0


def resolve_display_name(name: str | None = None) -> str | None:
    """``name`` if given, else ``$DISPLAY``; None when neither is set."""
    if name:
        return name
    return os.environ.get("DISPLAY") or None


def _probe(name: str) -> str | None:
    """Open and close a connection to ``name``; the error text on failure, None on success."""
    import mss

    try:
        # The plain XGetImage backend skips shared-memory setup, which a probe does not need.
        with mss.MSS(display=name, backend="xgetimage"):
            return None
    except mss.ScreenShotError as exc:
        return str(exc) or type(exc).__name__


def display_available(name: str | None = None) -> bool:
    """True when the X display ``name`` (default ``$DISPLAY``) can be opened."""
    resolved = resolve_display_name(name)
    return resolved is not None and _probe(resolved) is None


def x_connection_error(name: str | None, cause: object) -> NoDisplayError:
    """The :class:`NoDisplayError` to raise when connecting to ``name`` failed with ``cause``."""
    env = os.environ.get("DISPLAY")
    env_note = f" (DISPLAY={env!r})" if env and env != name else ""
    return NoDisplayError(
        f"Cannot open X display {name!r}{env_note}: {cause}. Check that the X server is running "
        f"and that the display name is right; or {_START_XVFB_HINT}."
    )


def require_display(name: str | None = None) -> str:
    """Return the display name to use, or raise :class:`NoDisplayError` saying how to get one."""
    resolved = resolve_display_name(name)
    if resolved is None:
        wayland = os.environ.get("WAYLAND_DISPLAY")
        wayland_note = (
            f" (WAYLAND_DISPLAY={wayland!r} is set, but capture needs X11: run the game under "
            f"XWayland and set DISPLAY)"
            if wayland
            else ""
        )
        raise NoDisplayError(
            f"DISPLAY is unset, so there is no X display to capture from{wayland_note}; "
            f"{_START_XVFB_HINT}."
        )
    error = _probe(resolved)
    if error is not None:
        raise x_connection_error(resolved, error)
    return resolved


class VirtualDisplay:
    """A private X server for headless runs, as a context manager.

    Inside the ``with`` block ``$DISPLAY`` names the virtual display (so child processes such as
    a game inherit it); on exit the previous value is restored and the server is stopped.
    ``visible=True`` uses Xephyr, a nested server shown in a window on the current display,
    which is handy to watch a headless run.
    """

    def __init__(
        self,
        size: tuple[int, int] = (800, 600),
        depth: int = 24,
        display: int | None = None,
        visible: bool = False,
    ) -> None:
        width, height = size
        if width <= 0 or height <= 0:
            raise ValueError(f"VirtualDisplay size must be positive, got {width}x{height}")
        if depth not in _CAPTURABLE_DEPTHS:
            raise ValueError(
                f"VirtualDisplay depth must be one of {_CAPTURABLE_DEPTHS} to be capturable, "
                f"got {depth}"
            )
        if display is not None and display < 0:
            raise ValueError(f"VirtualDisplay display number must be >= 0, got {display}")
        self.size = (int(width), int(height))
        self.depth = depth
        self.visible = visible
        self._requested = display
        self._server: Any = None
        self._name: str | None = None
        self._saved_env: str | None = None

    @property
    def program(self) -> str:
        """The X server executable this display runs."""
        return "Xephyr" if self.visible else "Xvfb"

    @property
    def name(self) -> str:
        """The display name, e.g. ``":99"``; only valid while started."""
        if self._name is None:
            raise VirtualDisplayError("VirtualDisplay is not started; use it in a 'with' block")
        return self._name

    @property
    def number(self) -> int:
        """The display number, e.g. 99 for ``":99"``."""
        return int(self.name.lstrip(":").split(".")[0])

    @property
    def running(self) -> bool:
        """True while the X server process is alive."""
        return self._server is not None and bool(self._server.is_alive())

    def start(self) -> VirtualDisplay:
        """Start the X server and point ``$DISPLAY`` at it."""
        if self._server is not None:
            raise VirtualDisplayError(f"VirtualDisplay {self._name} is already started")
        if shutil.which(self.program) is None:
            package = "xserver-xephyr" if self.visible else "xvfb"
            raise VirtualDisplayError(
                f"{self.program} is not installed, so no virtual display can be started: "
                f"apt-get install {package}"
            )
        if self.visible and resolve_display_name() is None:
            raise NoDisplayError(
                "VirtualDisplay(visible=True) opens a Xephyr window, which needs a real display, "
                "but DISPLAY is unset; use visible=False for a fully headless Xvfb display"
            )

        from pyvirtualdisplay import Display

        # An explicit display number goes on the server's command line; with -displayfd (which
        # pyvirtualdisplay uses when the server supports it) the server then reports that number.
        extra_args = [f":{self._requested}"] if self._requested is not None else []
        # Without -noreset the server resets itself whenever its last client disconnects, and
        # a connection made during that reset is dropped: between one capture and the next, or
        # while a game restarts, that turns into random "cannot open display" failures.
        extra_args.append("-noreset")
        server = Display(
            visible=self.visible,
            size=self.size,
            color_depth=self.depth,
            extra_args=extra_args,
            # We set DISPLAY ourselves so that restoring it does not depend on pyvirtualdisplay
            # having seen the same environment at start and stop.
            manage_global_env=False,
        )
        try:
            server.start()
        except Exception as exc:
            where = f" on :{self._requested}" if self._requested is not None else ""
            raise VirtualDisplayError(
                f"{self.program} failed to start{where} "
                f"({self.size[0]}x{self.size[1]}x{self.depth}): {exc}"
            ) from exc
        self._server = server
        if self._requested is not None:
            self._name = f":{self._requested}"
        else:
            self._name = str(server.new_display_var)
        error = _probe(self._name)
        if error is not None:
            self._stop_server()
            raise VirtualDisplayError(
                f"{self.program} started but display {self._name} cannot be opened: {error}"
            )
        self._saved_env = os.environ.get("DISPLAY")
        os.environ["DISPLAY"] = self._name
        return self

    def stop(self) -> None:
        """Restore ``$DISPLAY`` and stop the X server; safe to call twice."""
        if self._server is None:
            return
        if self._saved_env is None:
            os.environ.pop("DISPLAY", None)
        else:
            os.environ["DISPLAY"] = self._saved_env
        self._stop_server()

    def _stop_server(self) -> None:
        server, self._server = self._server, None
        self._name = None
        if server is None:
            return
        # pyvirtualdisplay stops the server with SIGKILL, which leaves its socket file behind in
        # /tmp/.X11-unix; SIGTERM lets it clean up, so display numbers do not pile up.
        if server.is_alive():
            try:
                os.kill(server.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            deadline = time.monotonic() + _STOP_TIMEOUT
            while server.is_alive() and time.monotonic() < deadline:
                time.sleep(0.01)
        server.stop()

    def __enter__(self) -> VirtualDisplay:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def __repr__(self) -> str:
        state = self._name if self._name is not None else "stopped"
        return f"VirtualDisplay({self.program} {state}, {self.size[0]}x{self.size[1]}x{self.depth})"
