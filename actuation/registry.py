"""The actuator backends by name: the one list every other place takes its names from."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .base import Actuator
from .recording import NullActuator, RecordingActuator
from .uinput import UInputGamepad
from .vgamepad_backend import VGamepad
from .vjoy import VJoy
from .xtest import XTestKeyboard

BACKENDS: dict[str, Callable[..., Actuator]] = {
    "xtest": XTestKeyboard,
    "uinput": UInputGamepad,
    "vjoy": VJoy,
    "vgamepad": VGamepad,
    "recording": RecordingActuator,
    "null": NullActuator,
}

# The backends a game profile or `play --actuator` may name. `recording` keeps what it was
# sent in memory for the caller to read back, which only code holding the object can do.
PROFILE_ACTUATORS: tuple[str, ...] = tuple(name for name in BACKENDS if name != "recording")


def make_actuator(name: str, /, **kwargs: Any) -> Actuator:
    """Create the backend called ``name`` (one of ``BACKENDS``) with ``kwargs``.

    ``name`` is positional-only, so a backend's own ``name=`` (the uinput device name) passes
    through: ``make_actuator("uinput", name="my pad")``.
    """
    key = name.strip().lower() if isinstance(name, str) else name
    try:
        factory = BACKENDS[key]
    except (KeyError, TypeError):
        raise ValueError(f"unknown actuator {name!r}; valid names: {', '.join(BACKENDS)}") from None
    return factory(**kwargs)
