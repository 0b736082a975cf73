"""Actuators that drive nothing: for tests, dry runs and logging what a policy would do."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from .base import DEFAULT_MAX_STEER_RATE, Actuator, Clock
from .controls import Controls


@dataclass(frozen=True)
class Record:
    """One applied command and the actuator-clock time it was applied."""

    time: float
    controls: Controls


class RecordingActuator(Actuator):
    """Keeps every applied Controls, after limits, in ``records``.

    ``on_apply`` is called with each applied Controls, including the neutral
    sent on close or by the safety net, so a caller can mirror them elsewhere
    (a file, a queue). ``record=False`` keeps nothing, which is ``NullActuator``.
    """

    def __init__(
        self,
        *,
        record: bool = True,
        on_apply: Callable[[Controls], None] | None = None,
        max_steer_rate: float | None = DEFAULT_MAX_STEER_RATE,
        clock: Clock = time.monotonic,
    ) -> None:
        self.record = record
        self.records: list[Record] = []
        self.released = False
        self._on_apply = on_apply
        super().__init__(max_steer_rate=max_steer_rate, clock=clock)

    @property
    def controls(self) -> list[Controls]:
        """The recorded Controls in order, without timestamps."""
        return [r.controls for r in self.records]

    def _apply(self, controls: Controls) -> None:
        if self.record:
            self.records.append(Record(self._clock(), controls))
        if self._on_apply is not None:
            self._on_apply(controls)

    def _release(self) -> None:
        self.released = True


class NullActuator(RecordingActuator):
    """Accepts and limits commands like any actuator, and discards them."""

    def __init__(
        self,
        *,
        max_steer_rate: float | None = DEFAULT_MAX_STEER_RATE,
        clock: Clock = time.monotonic,
    ) -> None:
        super().__init__(record=False, max_steer_rate=max_steer_rate, clock=clock)
