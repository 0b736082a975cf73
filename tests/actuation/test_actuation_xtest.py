"""XTestKeyboard against a real Xvfb server, observed through a second X connection."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest
from pixeldrive.actuation import (
    BackendUnavailableError,
    Controls,
    DeviceUnavailableError,
    KeyBindings,
    XTestKeyboard,
    XTestKeys,
    make_actuator,
)
from Xlib import XK, display

ARROWS = ("Left", "Right", "Up", "Down")


class KeyboardObserver:
    """Reads the server's keyboard state, as a game polling the keyboard would."""

    def __init__(self, name: str) -> None:
        self.display = display.Display(name)

    def down(self, keys: tuple[str, ...] = ARROWS) -> set[str]:
        keymap = self.display.query_keymap()
        pressed = set()
        for key in keys:
            code = self.display.keysym_to_keycode(XK.string_to_keysym(key))
            if keymap[code // 8] >> (code % 8) & 1:
                pressed.add(key)
        return pressed

    def any_key_down(self) -> bool:
        return any(self.display.query_keymap())

    def close(self) -> None:
        self.display.close()


@pytest.fixture
def observer(xvfb_display) -> Iterator[KeyboardObserver]:
    obs = KeyboardObserver(xvfb_display)
    yield obs
    obs.close()


@pytest.fixture
def keyboard(xvfb_display) -> Iterator[XTestKeyboard]:
    kb = XTestKeyboard(xvfb_display, max_steer_rate=None)
    yield kb
    kb.close()


def test_full_accel_holds_up_and_neutral_releases_it(keyboard, observer) -> None:
    assert observer.down() == set()
    keyboard.send(Controls(0.0, 1.0, 0.0))
    assert observer.down() == {"Up"}
    time.sleep(0.15)  # more than a period: full value stays held
    assert observer.down() == {"Up"}
    keyboard.neutral()
    assert observer.down() == set()


def test_full_left_holds_left_only(keyboard, observer) -> None:
    keyboard.send(Controls(-1.0, 0.0, 0.0))
    assert observer.down() == {"Left"}
    keyboard.send(Controls(1.0, 0.0, 1.0))
    assert observer.down() == {"Right", "Down"}
    assert keyboard.keys_down == {"Right", "Down"}


def test_close_leaves_no_key_down(xvfb_display, observer) -> None:
    kb = XTestKeyboard(xvfb_display, max_steer_rate=None)
    kb.send(Controls(-1.0, 1.0, 1.0))
    assert observer.down() == {"Left", "Up", "Down"}
    kb.close()
    assert not observer.any_key_down()
    kb.close()


def test_exception_inside_with_releases_keys(xvfb_display, observer) -> None:
    with pytest.raises(ZeroDivisionError), XTestKeyboard(xvfb_display, max_steer_rate=None) as kb:
        kb.send(Controls(1.0, 1.0, 0.0))
        assert observer.down() == {"Right", "Up"}
        _ = 1 / 0
    assert not observer.any_key_down()


def test_half_accel_is_held_about_half_the_time(xvfb_display, observer) -> None:
    with XTestKeyboard(xvfb_display, period=0.1) as kb:
        kb.send(Controls(0.0, 0.5, 0.0))
        samples = []
        end = time.monotonic() + 0.6
        while time.monotonic() < end:
            samples.append("Up" in observer.down(("Up",)))
            time.sleep(0.001)
    assert True in samples and False in samples
    assert sum(samples) / len(samples) == pytest.approx(0.5, abs=0.2)
    assert not observer.any_key_down()


def test_rate_limit_applies_to_keys_too(xvfb_display, observer) -> None:
    now = [0.0]
    with XTestKeyboard(xvfb_display, clock=lambda: now[0]) as kb:
        assert kb.send(Controls(-1.0, 0.0, 0.0)).steer == 0.0
        assert observer.down() == set()


def test_named_display_is_used_even_if_display_env_differs(
    xvfb_display, observer, monkeypatch
) -> None:
    monkeypatch.setenv("DISPLAY", ":149999")
    with make_actuator("xtest", display=xvfb_display, max_steer_rate=None) as kb:
        kb.send(Controls(0.0, 0.0, 1.0))
        assert observer.down() == {"Down"}


def test_display_from_env_when_none_given(xvfb_display, observer, monkeypatch) -> None:
    monkeypatch.setenv("DISPLAY", xvfb_display)
    with XTestKeyboard(max_steer_rate=None) as kb:
        kb.send(Controls(0.0, 1.0, 0.0))
        assert observer.down() == {"Up"}


def test_custom_bindings_press_those_keys(xvfb_display, observer) -> None:
    keys = KeyBindings(left="a", right="d", accel="w", brake="s")
    with XTestKeyboard(xvfb_display, keys, max_steer_rate=None) as kb:
        kb.send(Controls(-1.0, 1.0, 0.0))
        assert observer.down(("a", "d", "w", "s")) == {"a", "w"}
        assert observer.down() == set()
    assert not observer.any_key_down()


def test_unknown_key_name_is_rejected(xvfb_display) -> None:
    with pytest.raises(ValueError, match="NoSuchKey"):
        XTestKeyboard(xvfb_display, KeyBindings(accel="NoSuchKey"))


def test_key_taps_hold_each_key_in_turn_and_leave_none_down(
    xvfb_display, observer, monkeypatch
) -> None:
    import types

    from pixeldrive.actuation import xtest

    held: list[tuple[float, set[str]]] = []  # (seconds slept, keys down meanwhile)
    monkeypatch.setattr(xtest, "time", types.SimpleNamespace(
        sleep=lambda s: held.append((s, observer.down()))))
    tap = types.SimpleNamespace
    keys = XTestKeys(xvfb_display)
    try:
        keys.tap([tap(key="Up", hold=0.2, after=0.5), tap(key="Left", hold=0.1, after=0.0)])
        assert held == [(0.2, {"Up"}), (0.5, set()), (0.1, {"Left"}), (0.0, set())]
        with pytest.raises(ValueError, match="unknown key name 'NoSuchKey'"):
            keys.tap([tap(key="NoSuchKey", hold=0.1, after=0.0)])
    finally:
        keys.close()
    assert not observer.any_key_down()


def test_unreachable_display_names_it_and_the_fix() -> None:
    with pytest.raises(DeviceUnavailableError) as info:
        XTestKeyboard(":149999")
    message = str(info.value)
    assert "':149999'" in message and "Xvfb" in message and "DISPLAY" in message


def test_no_display_at_all(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(DeviceUnavailableError, match="DISPLAY is not set"):
        XTestKeyboard()


def test_missing_xlib_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "Xlib", None)
    with pytest.raises(BackendUnavailableError, match=r"pip install 'pixeldrive\[x11\]'"):
        XTestKeyboard(":0")


CHILD = """
import sys
from pixeldrive.actuation import Controls, XTestKeyboard
kb = XTestKeyboard(sys.argv[1], max_steer_rate=None)
kb.send(Controls(-1.0, 1.0, 0.0))
print("ready", flush=True)
# Keep the key thread busy so the signal tends to land inside send().
brake = 0.0
while True:
    brake = 1.0 - brake
    kb.send(Controls(-1.0, 1.0, brake))
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_releases_keys_held_by_another_process(
    xvfb_display, observer, child_env, sig
) -> None:
    # The X server keeps XTest keys down after their client dies, so the
    # process must release them itself before it goes.
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, xvfb_display],
        env=child_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "ready"
        assert {"Left", "Up"} <= observer.down()
        proc.send_signal(sig)
        # Uncaught KeyboardInterrupt also ends a Python process by SIGINT.
        assert proc.wait(timeout=10) == -sig
    finally:
        proc.kill()
        proc.wait()
    assert not observer.any_key_down()
