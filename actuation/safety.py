"""Process-wide safety net: every live actuator returns to neutral on exit or signal.

A driving agent that dies with a key held down or a trigger pulled keeps
driving the game (X servers keep XTest keys pressed after the client is gone),
so every open actuator is registered here. On SIGINT, SIGTERM, SIGHUP (the
terminal closed) or SIGQUIT (Ctrl-\\) the registry puts all of them in neutral
before the previous handler runs; at interpreter exit it neutralises and closes
them.
"""

from __future__ import annotations

import atexit
import logging
import os
import signal
import threading
from typing import Any, Protocol

log = logging.getLogger(__name__)

# SIGHUP and SIGQUIT exist only on POSIX; elsewhere the tuple holds what the platform has.
HANDLED_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")
    if hasattr(signal, name))


class _Releasable(Protocol):
    def neutral(self) -> None: ...

    def close(self) -> None: ...


# Re-entrant because a signal handler runs on the main thread and may interrupt
# code that already holds the lock.
_lock = threading.RLock()
# Strong references on purpose: an actuator dropped without close() must still
# be released at exit rather than silently garbage-collected with a key down.
_live: dict[int, _Releasable] = {}
_previous_handlers: dict[int, Any] = {}
_atexit_registered = False


def register(actuator: _Releasable) -> None:
    """Track ``actuator`` until ``unregister``; installs the exit and signal hooks once."""
    with _lock:
        _live[id(actuator)] = actuator
        _install_hooks()


def unregister(actuator: _Releasable) -> None:
    with _lock:
        _live.pop(id(actuator), None)


def live_actuators() -> list[Any]:
    """The actuators currently registered, oldest first."""
    with _lock:
        return list(_live.values())


def release_all() -> list[BaseException]:
    """Put every live actuator in neutral; returns the errors raised, after trying them all."""
    errors: list[BaseException] = []
    for actuator in live_actuators():
        try:
            actuator.neutral()
        except Exception as exc:
            log.error("could not return %r to neutral: %s", actuator, exc)
            errors.append(exc)
    return errors


def close_all() -> list[BaseException]:
    """Neutralise and close every live actuator; returns the errors raised."""
    errors: list[BaseException] = []
    for actuator in live_actuators():
        try:
            actuator.close()
        except Exception as exc:
            log.error("could not close %r: %s", actuator, exc)
            errors.append(exc)
    return errors


def _at_exit() -> None:
    # Closing, not just neutralising: backends with a worker thread (XTest)
    # would otherwise keep pressing keys while the interpreter shuts down.
    close_all()


def _on_signal(signum: int, frame: Any) -> None:
    release_all()
    previous = _previous_handlers.get(signum, signal.SIG_DFL)
    if callable(previous):
        # For SIGINT this is normally signal.default_int_handler, which raises
        # KeyboardInterrupt in the main thread as if we had never been here.
        previous(signum, frame)
        return
    if previous == signal.SIG_IGN:
        return
    # SIG_DFL, or a handler installed outside Python: die by the same signal so
    # the parent sees the usual exit status.
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _install_hooks() -> None:
    global _atexit_registered
    if not _atexit_registered:
        atexit.register(_at_exit)
        _atexit_registered = True
    # signal.signal only works on the main thread; an actuator opened on another
    # thread still gets the atexit hook, and the next main-thread one installs these.
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in HANDLED_SIGNALS:
        if sig in _previous_handlers:
            continue
        previous = signal.getsignal(sig)
        if previous == signal.SIG_IGN:
            # Respect a deliberate ignore (e.g. a supervisor that handles it).
            continue
        signal.signal(sig, _on_signal)
        _previous_handlers[sig] = previous


def signal_handlers_installed() -> dict[int, bool]:
    """For each handled signal, whether this module's handler is the current one."""
    return {int(sig): signal.getsignal(sig) is _on_signal for sig in HANDLED_SIGNALS}
