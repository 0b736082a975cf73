"""uinput, vJoy and vgamepad backends, driven through fakes of their libraries."""

from __future__ import annotations

import os
import subprocess
import sys
from collections import namedtuple
from types import SimpleNamespace

import pytest
from pixeldrive.actuation import (
    BackendUnavailableError,
    Controls,
    DeviceUnavailableError,
    UInputGamepad,
    VGamepad,
    VJoy,
    make_actuator,
)

# -- uinput -----------------------------------------------------------------

# Values from linux/input-event-codes.h.
FAKE_ECODES = SimpleNamespace(
    EV_SYN=0, EV_KEY=1, EV_ABS=3, BUS_USB=3,
    ABS_X=0, ABS_Y=1, ABS_Z=2, ABS_RX=3, ABS_RY=4, ABS_RZ=5,
    BTN_SOUTH=304, BTN_EAST=305, BTN_NORTH=307, BTN_WEST=308, BTN_TL=310, BTN_TR=311,
    BTN_SELECT=314, BTN_START=315, BTN_MODE=316, BTN_THUMBL=317, BTN_THUMBR=318,
)  # fmt: skip
FakeAbsInfo = namedtuple("FakeAbsInfo", "value min max fuzz flat resolution")


class FakeUInput:
    instances: list[FakeUInput] = []
    fail_with: BaseException | None = None

    def __init__(self, events, **kwargs) -> None:
        if FakeUInput.fail_with is not None:
            raise FakeUInput.fail_with
        self.events = events
        self.kwargs = kwargs
        self.state: dict[int, int] = {}
        self.log: list[tuple] = []
        self.closed = False
        FakeUInput.instances.append(self)

    def write(self, etype: int, code: int, value: int) -> None:
        assert not self.closed
        self.log.append(("write", etype, code, value))

    def syn(self) -> None:
        # Values become visible to readers only with the SYN_REPORT, as in the kernel.
        for entry in self.log[self._last_syn() :]:
            _, etype, code, value = entry
            assert etype == FAKE_ECODES.EV_ABS
            self.state[code] = value
        self.log.append(("syn",))

    def _last_syn(self) -> int:
        syns = [i for i, e in enumerate(self.log) if e == ("syn",)]
        return syns[-1] + 1 if syns else 0

    def close(self) -> None:
        self.closed = True


@pytest.fixture
def fake_evdev():
    FakeUInput.instances = []
    FakeUInput.fail_with = None
    yield SimpleNamespace(ecodes=FAKE_ECODES, AbsInfo=FakeAbsInfo, UInput=FakeUInput)
    FakeUInput.fail_with = None


@pytest.fixture
def devnode(tmp_path) -> str:
    path = tmp_path / "uinput"
    path.write_bytes(b"")
    return str(path)


def test_uinput_creates_an_xbox_style_gamepad(fake_evdev, devnode) -> None:
    with UInputGamepad(evdev=fake_evdev, devnode=devnode) as pad:
        (dev,) = FakeUInput.instances
        assert dev.kwargs["name"] == "pixeldrive virtual gamepad"
        assert dev.kwargs["devnode"] == devnode
        assert (dev.kwargs["vendor"], dev.kwargs["product"]) == (0x045E, 0x028E)
        axes = dict(dev.events[FAKE_ECODES.EV_ABS])
        assert set(axes) == {0, 1, 2, 3, 4, 5}
        assert (axes[FAKE_ECODES.ABS_X].min, axes[FAKE_ECODES.ABS_X].max) == (-32768, 32767)
        assert (axes[FAKE_ECODES.ABS_Z].min, axes[FAKE_ECODES.ABS_Z].max) == (0, 255)
        assert (axes[FAKE_ECODES.ABS_RZ].min, axes[FAKE_ECODES.ABS_RZ].max) == (0, 255)
        assert all(a.value == 0 for a in axes.values())
        buttons = dev.events[FAKE_ECODES.EV_KEY]
        assert FAKE_ECODES.BTN_SOUTH in buttons and FAKE_ECODES.BTN_START in buttons
        assert not pad.closed


def test_make_actuator_passes_the_uinput_device_name_through(fake_evdev, devnode) -> None:
    with make_actuator("uinput", name="my pad", evdev=fake_evdev, devnode=devnode):
        (dev,) = FakeUInput.instances
        assert dev.kwargs["name"] == "my pad"


@pytest.mark.parametrize(
    ("controls", "x", "rz", "z"),
    [
        (Controls(-1.0, 0.5, 1.0), -32767, 128, 255),
        (Controls(1.0, 1.0, 0.0), 32767, 255, 0),
        (Controls(0.5, 0.0, 0.2), 16384, 0, 51),
        (Controls.NEUTRAL, 0, 0, 0),
    ],
)
def test_uinput_axis_values(fake_evdev, devnode, controls, x, rz, z) -> None:
    with UInputGamepad(evdev=fake_evdev, devnode=devnode, max_steer_rate=None) as pad:
        pad.send(Controls(0.3, 0.3, 0.3))
        pad.send(controls)
        dev = FakeUInput.instances[0]
        ax = FAKE_ECODES
        assert dev.state == {ax.ABS_X: x, ax.ABS_RZ: rz, ax.ABS_Z: z}
        assert dev.log[-1] == ("syn",)


def test_uinput_close_zeroes_axes_then_destroys_device(fake_evdev, devnode) -> None:
    pad = UInputGamepad(evdev=fake_evdev, devnode=devnode, max_steer_rate=None)
    pad.send(Controls(-1.0, 1.0, 1.0))
    pad.close()
    pad.close()
    dev = FakeUInput.instances[0]
    assert dev.state == {0: 0, 2: 0, 5: 0}
    assert dev.closed
    assert dev.log.count(("syn",)) == 2


def test_uinput_missing_device_names_the_fix(tmp_path) -> None:
    missing = str(tmp_path / "no-uinput-here")
    with pytest.raises(DeviceUnavailableError) as info:
        UInputGamepad(devnode=missing)
    assert missing in str(info.value)
    assert "sudo modprobe uinput" in str(info.value)


def test_make_actuator_reaches_the_uinput_backend(tmp_path) -> None:
    with pytest.raises(DeviceUnavailableError, match="modprobe uinput"):
        make_actuator("uinput", devnode=str(tmp_path / "uinput"))


def test_uinput_default_device_is_checked(monkeypatch) -> None:
    seen = []
    monkeypatch.setattr(os.path, "exists", lambda p: seen.append(p) or False)
    with pytest.raises(DeviceUnavailableError, match="/dev/uinput does not exist"):
        UInputGamepad()
    assert seen == ["/dev/uinput"]


def test_uinput_unwritable_device_names_udev_and_input_group(devnode, monkeypatch) -> None:
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, m: False if p == devnode else real_access(p, m))
    with pytest.raises(DeviceUnavailableError) as info:
        UInputGamepad(devnode=devnode)
    message = str(info.value)
    assert "not writable" in message and "udev" in message and "input group" in message


def test_uinput_permission_error_from_evdev_is_explained(fake_evdev, devnode) -> None:
    FakeUInput.fail_with = PermissionError(13, "Permission denied")
    with pytest.raises(DeviceUnavailableError, match="input group"):
        UInputGamepad(evdev=fake_evdev, devnode=devnode)


def test_uinput_missing_evdev_names_the_extra(devnode, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "evdev", None)
    with pytest.raises(BackendUnavailableError, match=r"pip install 'pixeldrive\[uinput\]'"):
        UInputGamepad(devnode=devnode)
    with pytest.raises(ImportError):
        UInputGamepad(devnode=devnode)


# -- vJoy -------------------------------------------------------------------


class FakeVJoyDevice:
    instances: list[FakeVJoyDevice] = []
    fail_with: BaseException | None = None

    def __init__(self, rid: int) -> None:
        if FakeVJoyDevice.fail_with is not None:
            raise FakeVJoyDevice.fail_with
        self.rid = rid
        self.axes: dict[int, int] = {}
        FakeVJoyDevice.instances.append(self)

    def set_axis(self, usage: int, value: int) -> None:
        assert 0x0001 <= value <= 0x8000
        self.axes[usage] = value


@pytest.fixture
def fake_pyvjoy():
    FakeVJoyDevice.instances = []
    FakeVJoyDevice.fail_with = None
    relinquished: list[int] = []
    mod = SimpleNamespace(
        VJoyDevice=FakeVJoyDevice,
        _sdk=SimpleNamespace(RelinquishVJD=relinquished.append),
        relinquished=relinquished,
        **{f"HID_USAGE_{n}": 0x30 + i for i, n in enumerate("X Y Z RX RY RZ SL0 SL1 WHL".split())},
    )
    yield mod
    FakeVJoyDevice.fail_with = None


X, Y, Z, RX, RY, RZ = range(0x30, 0x36)


@pytest.mark.parametrize(
    ("controls", "expected"),
    [
        (Controls(-1.0, 1.0, 0.0), {X: 0x0001, RZ: 0x8000, Z: 0x0001}),
        (Controls(1.0, 0.0, 1.0), {X: 0x7FFF, RZ: 0x0001, Z: 0x8000}),
        (Controls(0.0, 0.5, 0.25), {X: 0x4000, RZ: 0x4001, Z: 0x2001}),
    ],
)
def test_vjoy_axis_values(fake_pyvjoy, controls, expected) -> None:
    with VJoy(device_id=2, pyvjoy=fake_pyvjoy, max_steer_rate=None) as joy:
        joy.send(controls)
        (dev,) = FakeVJoyDevice.instances
        assert dev.rid == 2
        assert dev.axes == expected


def test_vjoy_custom_axes(fake_pyvjoy) -> None:
    with VJoy(pyvjoy=fake_pyvjoy, accel_axis="Y", brake_axis="RY", max_steer_rate=None) as joy:
        joy.send(Controls(0.0, 1.0, 1.0))
        assert FakeVJoyDevice.instances[0].axes == {X: 0x4000, Y: 0x8000, RY: 0x8000}


def test_vjoy_rejects_bad_axes(fake_pyvjoy) -> None:
    with pytest.raises(ValueError, match="accel_axis"):
        VJoy(pyvjoy=fake_pyvjoy, accel_axis="Q")
    with pytest.raises(ValueError, match="different"):
        VJoy(pyvjoy=fake_pyvjoy, accel_axis="Z", brake_axis="Z")


def test_vjoy_close_centres_then_relinquishes(fake_pyvjoy) -> None:
    joy = VJoy(device_id=3, pyvjoy=fake_pyvjoy, max_steer_rate=None)
    joy.send(Controls(1.0, 1.0, 1.0))
    assert fake_pyvjoy.relinquished == []
    joy.close()
    assert FakeVJoyDevice.instances[0].axes == {X: 0x4000, RZ: 0x0001, Z: 0x0001}
    assert fake_pyvjoy.relinquished == [3]


def test_vjoy_driver_error_is_explained(fake_pyvjoy) -> None:
    FakeVJoyDevice.fail_with = OSError("vJoy device 1 is busy")
    with pytest.raises(DeviceUnavailableError, match="Configure vJoy"):
        VJoy(pyvjoy=fake_pyvjoy)


def test_vjoy_missing_library_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pyvjoy", None)
    with pytest.raises(BackendUnavailableError, match=r"pip install 'pixeldrive\[windows\]'"):
        VJoy()


# -- vgamepad ---------------------------------------------------------------


class FakeX360:
    instances: list[FakeX360] = []

    def __init__(self) -> None:
        self.pending = {"lx": 0, "ly": 0, "lt": 0, "rt": 0}
        self.report = dict(self.pending)
        self.updates = 0
        self.closed = False
        FakeX360.instances.append(self)

    def left_joystick(self, x_value: int, y_value: int) -> None:
        assert -32768 <= x_value <= 32767 and -32768 <= y_value <= 32767
        self.pending.update(lx=x_value, ly=y_value)

    def left_trigger(self, value: int) -> None:
        assert 0 <= value <= 255
        self.pending["lt"] = value

    def right_trigger(self, value: int) -> None:
        assert 0 <= value <= 255
        self.pending["rt"] = value

    def update(self) -> None:
        self.report = dict(self.pending)
        self.updates += 1

    def close(self) -> None:
        self.closed = True


@pytest.fixture
def fake_vgamepad():
    FakeX360.instances = []
    return SimpleNamespace(VX360Gamepad=FakeX360)


@pytest.mark.parametrize(
    ("controls", "report"),
    [
        (Controls(-1.0, 1.0, 0.0), {"lx": -32767, "ly": 0, "rt": 255, "lt": 0}),
        (Controls(0.5, 0.0, 0.6), {"lx": 16384, "ly": 0, "rt": 0, "lt": 153}),
        (Controls.NEUTRAL, {"lx": 0, "ly": 0, "rt": 0, "lt": 0}),
    ],
)
def test_vgamepad_stick_and_triggers(fake_vgamepad, controls, report) -> None:
    with VGamepad(vgamepad=fake_vgamepad, max_steer_rate=None) as pad:
        pad.send(Controls(0.9, 0.9, 0.9))
        pad.send(controls)
        (x360,) = FakeX360.instances
        assert x360.report == report
        assert x360.updates == 2


def test_vgamepad_close_releases_then_closes(fake_vgamepad) -> None:
    pad = VGamepad(vgamepad=fake_vgamepad, max_steer_rate=None)
    pad.send(Controls(1.0, 1.0, 1.0))
    pad.close()
    x360 = FakeX360.instances[0]
    assert x360.report == {"lx": 0, "ly": 0, "lt": 0, "rt": 0}
    assert x360.closed


def test_vgamepad_missing_library_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "vgamepad", None)
    with pytest.raises(BackendUnavailableError, match=r"pip install 'pixeldrive\[windows\]'"):
        VGamepad()


def test_vgamepad_that_fails_to_load_is_reported(tmp_path, monkeypatch) -> None:
    # vgamepad connects to ViGEmBus while being imported and raises if the driver is absent.
    (tmp_path / "vgamepad.py").write_text("raise Exception('VIGEM_ERROR_BUS_NOT_FOUND')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "vgamepad", raising=False)
    with pytest.raises(BackendUnavailableError) as info:
        VGamepad()
    assert "VIGEM_ERROR_BUS_NOT_FOUND" in str(info.value)
    assert "pixeldrive[windows]" in str(info.value)


def test_vgamepad_driver_error_is_explained() -> None:
    def broken() -> None:
        raise RuntimeError("The virtual device could not connect to ViGEmBus.")

    with pytest.raises(DeviceUnavailableError, match="ViGEmBus driver"):
        VGamepad(vgamepad=SimpleNamespace(VX360Gamepad=broken))


def test_importing_actuation_loads_no_platform_library(child_env) -> None:
    code = (
        "import sys, actuation; "
        "print(sorted(m for m in ('Xlib', 'evdev', 'pyvjoy', 'vgamepad') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=child_env, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]"
