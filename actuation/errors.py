"""Exceptions raised by the actuation package."""

from __future__ import annotations


class ActuatorError(RuntimeError):
    """An actuator could not be opened or could not apply a command."""


class ActuatorClosedError(ActuatorError):
    """A command was sent to an actuator that has already been closed."""


class BackendUnavailableError(ActuatorError, ImportError):
    """The platform library a backend needs is not installed or cannot load.

    It is also an ImportError so callers that probe optional backends with
    ``except ImportError`` keep working.
    """


class DeviceUnavailableError(ActuatorError):
    """The operating-system device a backend drives is missing or not accessible."""
