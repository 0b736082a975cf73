"""XTest key presses on an X display: the driving keyboard, and single keys for menus and resets.

`XTestKeys` is the one X client that fakes key events; `XTestKeyboard` (the actuator, analog
values as key duty cycles) and a game's reset sequence (`XTestKeys.tap`) both press through it.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Iterable
from typing import Any, Protocol

from ._deps import require
from .base import DEFAULT_MAX_STEER_RATE, Actuator, Clock
from .controls import Controls
from .errors import ActuatorError, DeviceUnavailableError
from .keyduty import DEFAULT_PERIOD, DutyCycleScheduler, KeyBindings

log = logging.getLogger(__name__)

DEFAULT_TICK = 0.005
_ACK_TIMEOUT = 2.0


class KeyTap(Protocol):
    """One key of a sequence: held `hold` seconds, then `after` seconds before the next."""

    key: str
    hold: float
    after: float


class XTestKeys:
    """A connection to one X display that presses and releases keys through XTest.

    ``display`` is an X display name such as ``":99"``; ``None`` means ``$DISPLAY``. A named
    display is used even when ``$DISPLAY`` points elsewhere. ``backend`` names what needs the
    keys in the error raised when python-xlib is missing. python-xlib connections are not
    thread-safe: one thread at a time uses an instance.
    """

    def __init__(self, display: str | None = None, *, backend: str = "XTest keys") -> None:
        require("Xlib", extra="x11", backend=backend, package="python-xlib")
        from Xlib import XK, X
        from Xlib import display as xdisplay
        from Xlib.ext import xtest

        self._X, self._XK, self._xtest = X, XK, xtest
        self.display_name = display if display is not None else os.environ.get("DISPLAY")
        if not self.display_name:
            raise DeviceUnavailableError(
                "no X display given and DISPLAY is not set; start one (e.g. `Xvfb :99 &`) "
                "and pass display=':99', or set DISPLAY"
            )
        try:
            self._display: Any = xdisplay.Display(self.display_name)
        except Exception as exc:
            raise DeviceUnavailableError(
                f"cannot open X display {self.display_name!r} ({exc}); start it (e.g. "
                f"`Xvfb {self.display_name} &`) or pass the display the game runs on, "
                "or set DISPLAY"
            ) from exc
        if self._display.query_extension("XTEST") is None:
            self.close()
            raise DeviceUnavailableError(f"X display {self.display_name!r} has no XTEST extension")

    def keycode(self, name: str) -> int:
        """The keycode of the X keysym called ``name`` (``xev`` shows any key's name)."""
        keysym = self._XK.string_to_keysym(name)
        if keysym == 0:
            raise ValueError(
                f"unknown key name {name!r}; use an X keysym name such as 'Left', 'Up', 'a', "
                "'space', 'Escape', 'Return' or 'F2'"
            )
        code = self._display.keysym_to_keycode(keysym)
        if code == 0:
            raise ValueError(
                f"key {name!r} has no keycode in the keyboard map of display "
                f"{self.display_name!r}"
            )
        return int(code)

    def down(self, code: int) -> None:
        """Queue a key press; ``sync`` sends it."""
        self._xtest.fake_input(self._display, self._X.KeyPress, code)

    def up(self, code: int) -> None:
        """Queue a key release; ``sync`` sends it."""
        self._xtest.fake_input(self._display, self._X.KeyRelease, code)

    def sync(self) -> None:
        """A round trip: returns once the server has processed every queued event."""
        self._display.sync()

    def tap(self, keys: Iterable[KeyTap]) -> None:
        """Press each key for its ``hold``, then wait its ``after``; never leaves one down."""
        for item in keys:
            code = self.keycode(item.key)
            self.down(code)
            self.sync()
            try:
                time.sleep(item.hold)
            finally:
                self.up(code)
                self.sync()
            time.sleep(item.after)

    def focus(self, window_id: int) -> None:
        """Give ``window_id`` the keyboard focus, where XTest keys go (a window manager may
        still move it later)."""
        window = self._display.create_resource_object("window", int(window_id))
        window.set_input_focus(self._X.RevertToParent, self._X.CurrentTime)
        self._display.sync()

    def move_pointer(self, x: int, y: int) -> None:
        """Put the pointer at screen position (x, y): without a window manager the keyboard
        focus follows it."""
        self._xtest.fake_input(self._display, self._X.MotionNotify, x=int(x), y=int(y))
        self._display.sync()

    def close(self) -> None:
        """Close the connection; safe to call twice."""
        display, self._display = self._display, None
        if display is not None:
            display.close()


class XTestKeyboard(Actuator):
    """Presses the bound keys on one X display through the XTest extension.

    Analog values become duty cycles over ``period`` seconds (see
    ``DutyCycleScheduler``). A worker thread re-evaluates the schedule every
    ``tick`` seconds; it is the only thread that talks to the X server, so a
    signal handler that neutralises this actuator on the main thread can never
    deadlock inside python-xlib. ``send`` returns once the server has the new
    key state.

    ``display`` is an X display name such as ``":99"``; ``None`` means
    ``$DISPLAY``. A named display is used even when ``$DISPLAY`` points elsewhere.
    """

    def __init__(
        self,
        display: str | None = None,
        bindings: KeyBindings | None = None,
        period: float = DEFAULT_PERIOD,
        tick: float = DEFAULT_TICK,
        *,
        max_steer_rate: float | None = DEFAULT_MAX_STEER_RATE,
        clock: Clock = time.monotonic,
    ) -> None:
        if not tick > 0:
            raise ValueError(f"tick must be positive, got {tick!r}")
        self.bindings = bindings if bindings is not None else KeyBindings()
        self.scheduler = DutyCycleScheduler(self.bindings, period)
        self.tick = float(tick)
        self.display_name = display if display is not None else os.environ.get("DISPLAY")
        self._keys: XTestKeys | None = None
        self._keycodes: dict[str, int] = {}
        self._down: set[int] = set()
        self._cond = threading.Condition(threading.RLock())
        self._target = Controls.NEUTRAL
        self._generation = 0
        self._done_generation = 0
        self._stopping = False
        self._failure: BaseException | None = None
        self._thread: threading.Thread | None = None
        super().__init__(max_steer_rate=max_steer_rate, clock=clock)

    @property
    def keys_down(self) -> frozenset[str]:
        """Bound keys this actuator currently holds down."""
        names = {code: name for name, code in self._keycodes.items()}
        return frozenset(names[c] for c in set(self._down))

    # -- Actuator hooks ------------------------------------------------------

    def _open(self) -> None:
        keys = XTestKeys(self.display_name, backend="XTestKeyboard")
        try:
            self._keycodes = {name: keys.keycode(name) for name in self.bindings.keys()}
            self._keys = keys
            self._thread = threading.Thread(
                target=self._run, name=f"xtest-keys{self.display_name}", daemon=True
            )
            self._thread.start()
        except BaseException:
            keys.close()
            raise

    def _apply(self, controls: Controls) -> None:
        with self._cond:
            self._raise_if_failed()
            self._generation += 1
            generation = self._generation
            self._target = controls
            self._cond.notify_all()
            done = self._cond.wait_for(
                lambda: self._done_generation >= generation or self._failure is not None,
                timeout=_ACK_TIMEOUT,
            )
            self._raise_if_failed()
        if not done:
            raise ActuatorError(
                f"X display {self.display_name!r} did not take the key state within "
                f"{_ACK_TIMEOUT:g} s"
            )

    def _release(self) -> None:
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=_ACK_TIMEOUT)
            if thread.is_alive():
                log.error("XTest key thread for %r did not stop", self.display_name)
                return
        # The worker releases its keys as it stops; this covers a worker that died.
        try:
            self._release_keys()
        finally:
            self._keys.close()

    # -- worker thread -------------------------------------------------------

    def _run(self) -> None:
        try:
            while True:
                with self._cond:
                    if self._stopping:
                        return
                    target, generation = self._target, self._generation
                self._sync_keys(self.scheduler.keys_down(time.monotonic(), target))
                with self._cond:
                    self._done_generation = generation
                    self._cond.notify_all()
                    if not self._stopping and self._generation == generation:
                        self._cond.wait(timeout=self.tick)
        except BaseException as exc:
            log.error("XTest key thread for %r failed: %s", self.display_name, exc)
            with self._cond:
                self._failure = exc
                self._cond.notify_all()
        finally:
            try:
                self._release_keys()
            except Exception as exc:
                log.error("could not release keys on %r: %s", self.display_name, exc)

    def _sync_keys(self, names: frozenset[str]) -> None:
        wanted = {self._keycodes[n] for n in names}
        if wanted == self._down:
            return
        # Releases first, so left and right are never down together even
        # for the instant between two fake events.
        for code in sorted(self._down - wanted):
            self._keys.up(code)
            self._down.discard(code)
        for code in sorted(wanted - self._down):
            self._keys.down(code)
            self._down.add(code)
        # A round trip, so the server has processed the events when send() returns.
        self._keys.sync()

    def _release_keys(self) -> None:
        if self._down:
            self._sync_keys(frozenset())

    def _raise_if_failed(self) -> None:
        if self._failure is not None:
            raise ActuatorError(
                f"XTest key thread for X display {self.display_name!r} failed: {self._failure}"
            ) from self._failure

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"<XTestKeyboard display={self.display_name!r} {state}>"
