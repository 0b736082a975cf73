"""The interface every backend implements, and the one place actuator limits live.

Backends only translate an already-safe ``Controls`` into device writes
(``_apply``) and free the device (``_release``); clipping, the steering rate
limit, the closed state, thread safety and registration with the process-wide
safety net are all handled here so no backend can forget one.
"""

from __future__ import annotations

import math
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from types import TracebackType

from . import safety
from .controls import Controls, ControlsLike
from .errors import ActuatorClosedError

Clock = Callable[[], float]

DEFAULT_MAX_STEER_RATE = 8.0
"""Steering units per second: full left to full right takes 0.25 s."""


class Actuator(ABC):
    """Sends Controls to something that drives: a virtual gamepad, a keyboard, a recorder.

    ``max_steer_rate`` bounds how fast steer may change, in units per second
    (steer spans 2 units), measured on ``clock``; ``None`` disables it. Accel
    and brake are not rate limited: releasing the throttle or braking hard must
    always be immediate. ``neutral()`` also bypasses the limit, because letting
    go of the wheel is the safe action.

    Subclasses set their own attributes, then call ``super().__init__``, which
    calls ``_open`` and registers the actuator with ``actuation.safety``.
    """

    def __init__(
        self,
        *,
        max_steer_rate: float | None = DEFAULT_MAX_STEER_RATE,
        clock: Clock = time.monotonic,
    ) -> None:
        if max_steer_rate is not None and not (
            math.isfinite(max_steer_rate) and max_steer_rate > 0
        ):
            raise ValueError(
                f"max_steer_rate must be a positive number or None, got {max_steer_rate!r}"
            )
        self._max_steer_rate = max_steer_rate
        self._clock = clock
        # Re-entrant so the signal handler, which runs on the main thread, can
        # neutralise an actuator whose send() it interrupted.
        self._lock = threading.RLock()
        self._closed = False
        self._last = Controls.NEUTRAL
        self._last_time = clock()
        self._open()
        safety.register(self)

    # -- backend hooks -------------------------------------------------------

    def _open(self) -> None:  # noqa: B027 - optional hook, empty by design
        """Acquire the device; runs once from ``__init__``."""

    @abstractmethod
    def _apply(self, controls: Controls) -> None:
        """Make the device reflect ``controls``, which are already clipped and rate limited."""

    @abstractmethod
    def _release(self) -> None:
        """Free the device; runs once, after the actuator was put in neutral."""

    # -- public interface ----------------------------------------------------

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def max_steer_rate(self) -> float | None:
        return self._max_steer_rate

    @property
    def last_applied(self) -> Controls:
        """The Controls most recently applied to the device (after all limits)."""
        return self._last

    def send(self, controls: ControlsLike) -> Controls:
        """Apply ``controls`` within the limits; returns what was actually applied.

        Accepts Controls or any array-like ``[steer, accel, brake]``; raw values
        are clipped, NaN or inf raises ValueError.
        """
        target = Controls.coerce(controls)
        with self._lock:
            if self._closed:
                raise ActuatorClosedError(
                    f"{self!r} is closed; create a new actuator to send again"
                )
            now = self._clock()
            limited = self._limit(target, now)
            self._apply(limited)
            self._last = limited
            self._mark(now)
            return limited

    def neutral(self) -> None:
        """Centre the steering and release both pedals now. Does nothing once closed."""
        with self._lock:
            if self._closed:
                return
            self._apply(Controls.NEUTRAL)
            self._last = Controls.NEUTRAL
            self._mark(self._clock())

    def _mark(self, now: float) -> None:
        # Never moved backwards: after a clock that stepped back, the time to the next send
        # is measured from the latest instant seen, so stepping back then forward again
        # grants no move that did not really have the time.
        self._last_time = max(self._last_time, now)

    def close(self) -> None:
        """Go neutral, then free the device. Safe to call more than once.

        The device is freed even if going neutral fails; that error is raised
        afterwards.
        """
        with self._lock:
            if self._closed:
                return
            try:
                self.neutral()
            finally:
                self._closed = True
                safety.unregister(self)
                self._release()

    def __enter__(self) -> Actuator:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"<{type(self).__name__} {state}>"

    # -- limits --------------------------------------------------------------

    def _limit(self, target: Controls, now: float) -> Controls:
        if self._max_steer_rate is None:
            return target
        # A clock that steps backwards must not grant a larger move.
        elapsed = max(now - self._last_time, 0.0)
        max_step = self._max_steer_rate * elapsed
        previous = self._last.steer
        step = min(max(target.steer - previous, -max_step), max_step)
        if step == target.steer - previous:
            return target
        return Controls.clipped(previous + step, target.accel, target.brake)
