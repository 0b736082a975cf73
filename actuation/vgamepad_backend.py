"""Windows virtual Xbox 360 pad through the ViGEmBus driver (vgamepad).

Left stick X is steer (``round(steer * 32767)``, left stick Y stays centred),
the right trigger is accel and the left trigger is brake (0 .. 255), the
default mapping of most racing games for an Xbox pad.
"""

from __future__ import annotations

import time
from types import ModuleType
from typing import Any

from ._deps import require
from .base import DEFAULT_MAX_STEER_RATE, Actuator, Clock
from .controls import Controls
from .errors import DeviceUnavailableError

STICK_MAX = 32767
TRIGGER_MAX = 255


class VGamepad(Actuator):
    """A virtual Xbox 360 controller created with ``vgamepad.VX360Gamepad``.

    ``vgamepad`` can be replaced by any object with a ``VX360Gamepad`` like
    vgamepad's, which is how this is exercised off Windows.
    """

    def __init__(
        self,
        *,
        vgamepad: ModuleType | Any | None = None,
        max_steer_rate: float | None = DEFAULT_MAX_STEER_RATE,
        clock: Clock = time.monotonic,
    ) -> None:
        self._vgamepad = vgamepad
        self._pad: Any = None
        super().__init__(max_steer_rate=max_steer_rate, clock=clock)

    def _open(self) -> None:
        mod = self._vgamepad
        if mod is None:
            # vgamepad connects to ViGEmBus at import time, so a missing driver
            # shows up here too and is reported with the install hint.
            mod = require("vgamepad", extra="windows", backend="VGamepad")
        self._vgamepad = mod
        try:
            self._pad = mod.VX360Gamepad()
        except Exception as exc:
            raise DeviceUnavailableError(
                f"cannot create a virtual Xbox 360 pad ({type(exc).__name__}: {exc}); "
                "install the ViGEmBus driver (https://github.com/nefarius/ViGEmBus/releases)"
            ) from exc

    def _apply(self, controls: Controls) -> None:
        self._pad.left_joystick(x_value=round(controls.steer * STICK_MAX), y_value=0)
        self._pad.right_trigger(value=round(controls.accel * TRIGGER_MAX))
        self._pad.left_trigger(value=round(controls.brake * TRIGGER_MAX))
        # The pad only changes on update(), so all three move in one report.
        self._pad.update()

    def _release(self) -> None:
        pad, self._pad = self._pad, None
        # close() exists in newer vgamepad; older ones free the pad when collected.
        close = getattr(pad, "close", None)
        if close is not None:
            close()
