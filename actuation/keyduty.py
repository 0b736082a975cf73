"""Analog Controls to digital keys by duty cycling (pure; no X needed).

A keyboard game only knows "held" or "not held", so a steer of 0.3 becomes the
right key held for 30% of every period. The period should span several game
frames (0.1 s is six frames at 60 Hz): a press much shorter than a frame may
never be seen by a game that polls key state once per frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .controls import Controls

DEFAULT_PERIOD = 0.1


@dataclass(frozen=True)
class KeyBindings:
    """Key names for each control, as X keysym names (``Left``, ``Up``, ``a``, ``space``)."""

    left: str = "Left"
    right: str = "Right"
    accel: str = "Up"
    brake: str = "Down"

    def __post_init__(self) -> None:
        names = self.keys()
        for field_name, name in zip(("left", "right", "accel", "brake"), names, strict=True):
            if not isinstance(name, str) or not name:
                raise ValueError(f"key binding {field_name} must be a non-empty key name")
        # One physical key serving two controls would make "never both" meaningless.
        if len(set(names)) != len(names):
            raise ValueError(f"key bindings must be four different keys, got {names}")

    def keys(self) -> tuple[str, str, str, str]:
        return (self.left, self.right, self.accel, self.brake)


class DutyCycleScheduler:
    """Says which keys should be down at a given time for given Controls.

    Within each period of ``period`` seconds, measured from ``origin``, a key
    whose value is ``v`` is down for the first ``v * period`` seconds. Value 0
    is never pressed and value 1 is held continuously. Negative steer uses the
    left key and positive steer the right key, so the two are never down
    together. The answer depends only on the arguments, so the schedule is the
    same however often, or however irregularly, it is asked.
    """

    def __init__(
        self,
        bindings: KeyBindings | None = None,
        period: float = DEFAULT_PERIOD,
        origin: float = 0.0,
    ) -> None:
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        self.bindings = bindings if bindings is not None else KeyBindings()
        self.period = float(period)
        self.origin = float(origin)

    def phase(self, now: float) -> float:
        """Position within the current period, in [0, 1)."""
        fraction = ((now - self.origin) % self.period) / self.period
        # Float modulo can land exactly on 1.0 for times just below a boundary.
        return fraction if fraction < 1.0 else 0.0

    def keys_down(self, now: float, controls: Controls) -> frozenset[str]:
        phase = self.phase(now)
        b = self.bindings
        down: set[str] = set()
        if controls.steer < 0 and phase < -controls.steer:
            down.add(b.left)
        elif controls.steer > 0 and phase < controls.steer:
            down.add(b.right)
        if phase < controls.accel:
            down.add(b.accel)
        if phase < controls.brake:
            down.add(b.brake)
        return frozenset(down)
