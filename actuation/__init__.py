"""Actuation: turn Controls(steer, accel, brake) into input a game accepts.

Every backend is an ``Actuator``; pick one by name with ``make_actuator`` (``registry.py``
lists the names). ``XTestKeys`` also presses single keys, for a game's menus and resets.
Platform libraries are imported only when their backend is created.
"""

from __future__ import annotations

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
from .registry import BACKENDS, PROFILE_ACTUATORS, make_actuator
from .safety import release_all
from .uinput import UInputGamepad
from .vgamepad_backend import VGamepad
from .vjoy import VJoy
from .xtest import KeyTap, XTestKeyboard, XTestKeys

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
    "KeyTap",
    "NullActuator",
    "PROFILE_ACTUATORS",
    "Record",
    "RecordingActuator",
    "UInputGamepad",
    "VGamepad",
    "VJoy",
    "XTestKeyboard",
    "XTestKeys",
    "make_actuator",
    "release_all",
]
