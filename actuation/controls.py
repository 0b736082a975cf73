"""The one command type every actuator accepts."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, fields
from typing import ClassVar, TypeAlias

import numpy as np

# Inclusive bounds per field; the order matches ``as_array``.
_BOUNDS: dict[str, tuple[float, float]] = {
    "steer": (-1.0, 1.0),
    "accel": (0.0, 1.0),
    "brake": (0.0, 1.0),
}
# The same bounds as arrays in `as_array` order: the action space of every env and agent.
ACTION_LOW = np.array([low for low, _ in _BOUNDS.values()], np.float32)
ACTION_HIGH = np.array([high for _, high in _BOUNDS.values()], np.float32)


def _as_finite_float(name: str, value: object) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number!r}")
    return number


@dataclass(frozen=True)
class Controls:
    """One driving command.

    ``steer`` is in [-1, 1] with -1 full left and +1 full right; ``accel`` and
    ``brake`` are pedal positions in [0, 1]. The constructor rejects values out
    of range; use ``clipped`` or ``from_array`` for raw policy outputs, which
    are clipped. Non-finite values are rejected everywhere, because clipping a
    NaN would silently turn a broken network into a plausible command.
    """

    steer: float = 0.0
    accel: float = 0.0
    brake: float = 0.0

    NEUTRAL: ClassVar[Controls]

    def __post_init__(self) -> None:
        for f in fields(self):
            low, high = _BOUNDS[f.name]
            value = _as_finite_float(f.name, getattr(self, f.name))
            if not low <= value <= high:
                raise ValueError(
                    f"{f.name}={value!r} is outside [{low:g}, {high:g}]; "
                    "use Controls.clipped() to clip raw values"
                )
            # Normalise numpy scalars and ints so equality and hashing behave.
            object.__setattr__(self, f.name, value + 0.0)

    @classmethod
    def clipped(cls, steer: float = 0.0, accel: float = 0.0, brake: float = 0.0) -> Controls:
        """Build Controls, clipping each value into its range; NaN or inf raises ValueError."""
        values = {"steer": steer, "accel": accel, "brake": brake}
        kwargs = {}
        for name, raw in values.items():
            low, high = _BOUNDS[name]
            kwargs[name] = min(max(_as_finite_float(name, raw), low), high)
        return cls(**kwargs)

    @classmethod
    def from_array(cls, values: Iterable[float] | np.ndarray) -> Controls:
        """Build Controls from ``[steer, accel, brake]``, clipping out-of-range values."""
        try:
            array = np.asarray(values, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"expected 3 numbers [steer, accel, brake], got {values!r}") from exc
        if array.shape != (3,):
            raise ValueError(f"expected 3 numbers [steer, accel, brake], got {array.size} values")
        return cls.clipped(float(array[0]), float(array[1]), float(array[2]))

    @classmethod
    def coerce(cls, value: ControlsLike) -> Controls:
        """Return ``value`` unchanged if it is Controls, else parse it with ``from_array``."""
        if isinstance(value, Controls):
            return value
        return cls.from_array(value)

    def as_array(self) -> np.ndarray:
        """Return ``[steer, accel, brake]`` as a float32 array of shape (3,)."""
        return np.array([self.steer, self.accel, self.brake], dtype=np.float32)

    @property
    def is_neutral(self) -> bool:
        return self.steer == 0.0 and self.accel == 0.0 and self.brake == 0.0


Controls.NEUTRAL = Controls(0.0, 0.0, 0.0)

ControlsLike: TypeAlias = Controls | Iterable[float] | np.ndarray
