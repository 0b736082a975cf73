"""VirtualDisplay lifetime and the no-display errors."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from pixeldrive.capture import (
    NoDisplayError,
    ScreenCapture,
    VirtualDisplay,
    VirtualDisplayError,
    display_available,
    require_display,
)

# A display number nobody uses: nothing listens there, so connecting must fail.
MISSING = ":5791"


def _free_display_number() -> int:
    for number in range(150, 300):
        if (
            not Path(f"/tmp/.X11-unix/X{number}").exists()
            and not Path(f"/tmp/.X{number}-lock").exists()
        ):
            return number
    raise AssertionError("no free X display number in 150..299")


def test_missing_display_is_not_available() -> None:
    assert not Path(f"/tmp/.X11-unix/X{MISSING[1:]}").exists()
    assert display_available(MISSING) is False


def test_virtual_display_sets_and_restores_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DISPLAY", MISSING)
    with VirtualDisplay(size=(320, 240)) as vd:
        assert os.environ["DISPLAY"] == vd.name != MISSING
        assert vd.name.startswith(":")
        assert display_available() is True
        assert require_display() == vd.name
        name = vd.name
    assert os.environ["DISPLAY"] == MISSING
    assert display_available(name) is False


def test_virtual_display_restores_unset_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    with VirtualDisplay(size=(64, 48)) as vd:
        assert os.environ["DISPLAY"] == vd.name
    assert "DISPLAY" not in os.environ


def test_virtual_display_explicit_number_and_size() -> None:
    number = _free_display_number()
    with VirtualDisplay(size=(320, 200), display=number) as vd:
        assert vd.name == f":{number}"
        assert vd.number == number
        assert vd.running
        with ScreenCapture(display=vd.name) as cap:
            assert cap.grab().image.shape == (200, 320, 3)
    assert not vd.running
    with pytest.raises(VirtualDisplayError, match="not started"):
        _ = vd.name


def test_virtual_display_on_a_taken_number_fails_clearly(vdisplay: VirtualDisplay) -> None:
    with pytest.raises(VirtualDisplayError, match=f"failed to start on {vdisplay.name}"):
        VirtualDisplay(display=vdisplay.number).start()


def test_missing_xvfb_says_how_to_install(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(VirtualDisplayError, match="apt-get install xvfb"):
        VirtualDisplay().start()


def test_bad_depth_is_refused() -> None:
    with pytest.raises(ValueError, match="depth"):
        VirtualDisplay(depth=16)


def test_unset_display_says_how_to_fix(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert display_available() is False
    with pytest.raises(NoDisplayError) as info:
        require_display()
    text = str(info.value)
    assert "DISPLAY is unset" in text
    assert "--headless" in text and "Xvfb" in text


def test_display_that_cannot_be_opened(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DISPLAY", MISSING)
    with pytest.raises(NoDisplayError) as info:
        require_display()
    text = str(info.value)
    assert f"Cannot open X display {MISSING!r}" in text
    assert "--headless" in text and "Xvfb" in text
    with pytest.raises(NoDisplayError, match="Cannot open X display"):
        ScreenCapture()
    with pytest.raises(NoDisplayError, match="Cannot open X display"):
        ScreenCapture(region="0,0,10,10", display=MISSING)
