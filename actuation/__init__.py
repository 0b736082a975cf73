"""Actuation: turn Controls(steer, accel, brake) into input a game accepts.

Every backend is an ``Actuator``; pick one by name with ``make_actuator``.
Platform libraries are imported only when their backend is created.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .base import DEFAULT_MAX_STEER_RATE, Actuator
from .controls import ACTION_HIGH, ACTION_LOW, Controls, ControlsLike
from .errors import (
    ActuatorClosedError,
    ActuatorError,
    BackendUnavailableError,
    DeviceUnavailableError,
)
from .keyduty import DutyCycleScheduler, KeyBindings
from .recording import NullActuator, Record, RecordingActuator
from .safety import release_all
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


__all__ = [
    "ACTION_HIGH",
    "ACTION_LOW",
    "BACKENDS",
    "DEFAULT_MAX_STEER_RATE",
    "Actuator",
    "ActuatorClosedError",
    "ActuatorError",
    "BackendUnavailableError",
    "Controls",
    "ControlsLike",
    "DeviceUnavailableError",
    "DutyCycleScheduler",
    "KeyBindings",
    "NullActuator",
    "Record",
    "RecordingActuator",
    "UInputGamepad",
    "VGamepad",
    "VJoy",
    "XTestKeyboard",
    "make_actuator",
    "release_all",
]
