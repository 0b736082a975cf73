"""Linux virtual gamepad through /dev/uinput (python-evdev).

The device copies the layout the Linux ``xpad`` driver gives an Xbox 360
pad, and its USB ids, so SDL-based games and Steam Input map it as a known
controller without configuration:

==============  ============  ====================  ===============
control         evdev code    value range           SDL name
==============  ============  ====================  ===============
steer           ABS_X         -32767 .. 32767       leftx
(centred)       ABS_Y         0                     lefty
brake           ABS_Z         0 .. 255              lefttrigger
(centred)       ABS_RX/RY     0                     rightx/righty
accel           ABS_RZ        0 .. 255              righttrigger
==============  ============  ====================  ===============

The sticks are declared -32768 .. 32767 and the triggers 0 .. 255, as xpad
does; steer is scaled symmetrically (``round(steer * 32767)``) so full left
and full right are equally far from centre. The device also has the usual pad
buttons (A, B, X, Y, shoulders, back/start/guide, stick clicks); none is
ever pressed, they are there so games classify it as a gamepad.
"""

from __future__ import annotations

import os
import time
from types import ModuleType
from typing import Any

from ._deps import require
from .base import DEFAULT_MAX_STEER_RATE, Actuator, Clock
from .controls import Controls
from .errors import DeviceUnavailableError

DEFAULT_DEVNODE = "/dev/uinput"
STICK_MAX = 32767
TRIGGER_MAX = 255
XBOX360_VENDOR = 0x045E
XBOX360_PRODUCT = 0x028E

_BUTTONS = (
    "BTN_SOUTH",
    "BTN_EAST",
    "BTN_NORTH",
    "BTN_WEST",
    "BTN_TL",
    "BTN_TR",
    "BTN_SELECT",
    "BTN_START",
    "BTN_MODE",
    "BTN_THUMBL",
    "BTN_THUMBR",
)

_FIX_MISSING = (
    "load the uinput kernel module with `sudo modprobe uinput` (add `uinput` to "
    "/etc/modules-load.d/uinput.conf to load it at boot)"
)
_FIX_PERMISSION = (
    "allow your user to write it: add a udev rule such as "
    '`KERNEL=="uinput", GROUP="input", MODE="0660"` in '
    "/etc/udev/rules.d/99-uinput.rules, run `sudo udevadm control --reload && sudo "
    "udevadm trigger`, add yourself to the input group with `sudo usermod -aG input $USER` "
    "and log in again"
)


def check_uinput_device(devnode: str = DEFAULT_DEVNODE) -> None:
    """Raise DeviceUnavailableError, naming the fix, unless ``devnode`` exists and is writable."""
    if not os.path.exists(devnode):
        raise DeviceUnavailableError(f"{devnode} does not exist; {_FIX_MISSING}")
    if not os.access(devnode, os.W_OK):
        raise DeviceUnavailableError(f"{devnode} is not writable by this user; {_FIX_PERMISSION}")


def axis_values(controls: Controls) -> dict[str, int]:
    """The evdev axis values that represent ``controls`` on this device."""
    return {
        "ABS_X": round(controls.steer * STICK_MAX),
        "ABS_Z": round(controls.brake * TRIGGER_MAX),
        "ABS_RZ": round(controls.accel * TRIGGER_MAX),
    }


class UInputGamepad(Actuator):
    """A virtual Xbox-360-style gamepad created with python-evdev's ``UInput``.

    ``devnode`` and ``evdev`` (the module, or any object with ``ecodes``,
    ``AbsInfo`` and ``UInput`` like it) can be replaced, which is how this is
    exercised without a uinput device.
    """

    def __init__(
        self,
        name: str = "pixeldrive virtual gamepad",
        *,
        devnode: str = DEFAULT_DEVNODE,
        vendor: int = XBOX360_VENDOR,
        product: int = XBOX360_PRODUCT,
        evdev: ModuleType | Any | None = None,
        max_steer_rate: float | None = DEFAULT_MAX_STEER_RATE,
        clock: Clock = time.monotonic,
    ) -> None:
        self.name = name
        self.devnode = devnode
        self.vendor = vendor
        self.product = product
        self._evdev = evdev
        self._device: Any = None
        super().__init__(max_steer_rate=max_steer_rate, clock=clock)

    def _open(self) -> None:
        check_uinput_device(self.devnode)
        ev = self._evdev
        if ev is None:
            ev = require("evdev", extra="uinput", backend="UInputGamepad")
        self._evdev = ev
        e = ev.ecodes

        def axis(low: int, high: int) -> Any:
            return ev.AbsInfo(value=0, min=low, max=high, fuzz=0, flat=0, resolution=0)

        stick = axis(-STICK_MAX - 1, STICK_MAX)
        trigger = axis(0, TRIGGER_MAX)
        capabilities = {
            e.EV_KEY: [getattr(e, b) for b in _BUTTONS],
            e.EV_ABS: [
                (e.ABS_X, stick),
                (e.ABS_Y, stick),
                (e.ABS_Z, trigger),
                (e.ABS_RX, stick),
                (e.ABS_RY, stick),
                (e.ABS_RZ, trigger),
            ],
        }
        self._codes = {n: getattr(e, n) for n in ("ABS_X", "ABS_Z", "ABS_RZ")}
        self._ev_abs = e.EV_ABS
        try:
            self._device = ev.UInput(
                capabilities,
                name=self.name,
                vendor=self.vendor,
                product=self.product,
                version=0x0110,
                bustype=e.BUS_USB,
                devnode=self.devnode,
            )
        except PermissionError as exc:
            raise DeviceUnavailableError(
                f"cannot open {self.devnode}: {exc}; {_FIX_PERMISSION}"
            ) from exc
        except (OSError, getattr(ev, "UInputError", OSError)) as exc:
            raise DeviceUnavailableError(
                f"cannot create a uinput device on {self.devnode}: {exc}; {_FIX_MISSING}"
            ) from exc

    def _apply(self, controls: Controls) -> None:
        for name, value in axis_values(controls).items():
            self._device.write(self._ev_abs, self._codes[name], value)
        # One SYN_REPORT per command, so readers see steer and pedals change together.
        self._device.syn()

    def _release(self) -> None:
        self._device.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"<UInputGamepad {self.name!r} on {self.devnode} {state}>"
