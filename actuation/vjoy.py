"""Windows virtual joystick through the vJoy driver (pyvjoy).

vJoy axes take values 0x0001 .. 0x8000. Steer is centred at 0x4000 and scaled
symmetrically (``0x4000 + round(steer * 0x3FFF)``, so 0x0001 .. 0x7FFF); pedals
run 0x0001 (released) .. 0x8000 (floored). Default axes follow the Xbox layout
the other gamepad backends use: X = steer, Z = brake, RZ = accel; any of them
can be moved to another vJoy axis (Y, RX, RY, SL0, SL1, WHL) to suit a game.
"""

from __future__ import annotations

import time
from types import ModuleType
from typing import Any

from ._deps import require
from .base import DEFAULT_MAX_STEER_RATE, Actuator, Clock
from .controls import Controls
from .errors import DeviceUnavailableError

AXIS_MIN = 0x0001
AXIS_MAX = 0x8000
AXIS_CENTER = 0x4000
_AXIS_NAMES = ("X", "Y", "Z", "RX", "RY", "RZ", "SL0", "SL1", "WHL")


def steer_value(steer: float) -> int:
    return AXIS_CENTER + round(steer * (AXIS_CENTER - AXIS_MIN))


def pedal_value(pedal: float) -> int:
    return AXIS_MIN + round(pedal * (AXIS_MAX - AXIS_MIN))


class VJoy(Actuator):
    """Drives vJoy device ``device_id`` (1-based, as in "Configure vJoy").

    ``pyvjoy`` can be replaced by any object with pyvjoy's ``VJoyDevice`` and
    ``HID_USAGE_*`` names, which is how this is exercised off Windows.
    """

    def __init__(
        self,
        device_id: int = 1,
        *,
        steer_axis: str = "X",
        accel_axis: str = "RZ",
        brake_axis: str = "Z",
        pyvjoy: ModuleType | Any | None = None,
        max_steer_rate: float | None = DEFAULT_MAX_STEER_RATE,
        clock: Clock = time.monotonic,
    ) -> None:
        axes = {"steer": steer_axis, "accel": accel_axis, "brake": brake_axis}
        for role, axis in axes.items():
            if axis not in _AXIS_NAMES:
                raise ValueError(
                    f"{role}_axis must be one of {', '.join(_AXIS_NAMES)}, got {axis!r}"
                )
        if len(set(axes.values())) != len(axes):
            raise ValueError(f"steer, accel and brake need three different axes, got {axes}")
        self.device_id = device_id
        self.axes = axes
        self._pyvjoy = pyvjoy
        self._device: Any = None
        super().__init__(max_steer_rate=max_steer_rate, clock=clock)

    def _open(self) -> None:
        mod = self._pyvjoy
        if mod is None:
            mod = require("pyvjoy", extra="windows", backend="VJoy")
        self._pyvjoy = mod
        self._usage = {role: getattr(mod, f"HID_USAGE_{axis}") for role, axis in self.axes.items()}
        try:
            self._device = mod.VJoyDevice(self.device_id)
        except Exception as exc:
            raise DeviceUnavailableError(
                f"cannot acquire vJoy device {self.device_id} ({type(exc).__name__}: {exc}); "
                "install the vJoy driver, enable this device with its axes in 'Configure "
                "vJoy', and make sure no other program holds it"
            ) from exc

    def _apply(self, controls: Controls) -> None:
        self._device.set_axis(self._usage["steer"], steer_value(controls.steer))
        self._device.set_axis(self._usage["accel"], pedal_value(controls.accel))
        self._device.set_axis(self._usage["brake"], pedal_value(controls.brake))

    def _release(self) -> None:
        # VJoyDevice has no close; relinquishing lets other programs acquire the device.
        relinquish = getattr(getattr(self._pyvjoy, "_sdk", None), "RelinquishVJD", None)
        if relinquish is not None:
            relinquish(self.device_id)
        self._device = None

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"<VJoy device {self.device_id} {state}>"
