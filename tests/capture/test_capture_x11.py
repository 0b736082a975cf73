"""Window lookup by title on the virtual display."""

from __future__ import annotations

import sys
import time

import numpy as np
import pytest
from capture_testlib import HEIGHT, WIDTH, expected_window_image
from pixeldrive.capture import (
    Region,
    ScreenCapture,
    WindowClosedError,
    WindowHiddenError,
    WindowNotFoundError,
    X11Connection,
    XlibMissingError,
    find_window,
    list_windows,
    window_region,
)


def test_find_by_substring_exact_and_regex(vdisplay, tk_window) -> None:
    alpha = tk_window("Alpha Circuit 7", x=40, y=30)
    tk_window("Beta Ring 7", x=300, y=200)
    name = vdisplay.name

    found = find_window("alpha circ", name)
    assert found.title == alpha.title
    assert found.region == Region(40, 30, WIDTH, HEIGHT)

    assert find_window("Beta Ring 7", name, match="exact").region == Region(300, 200, WIDTH, HEIGHT)
    with pytest.raises(WindowNotFoundError):
        find_window("beta ring 7", name, match="exact")
    assert find_window(r"^Beta\s+R.*7$", name, match="regex").title == "Beta Ring 7"
    with pytest.raises(ValueError, match="regex"):
        find_window("(", name, match="regex")
    with pytest.raises(ValueError, match="match mode"):
        find_window("Alpha", name, match="fuzzy")  # type: ignore[arg-type]


def test_unicode_title_is_found_case_insensitively(vdisplay, tk_window) -> None:
    window = tk_window("Nürburgring Ω Nordschleife", x=60, y=70)
    found = find_window("NÜRBURGRING ω", vdisplay.name)
    assert found.title == window.title
    assert found.region == Region(60, 70, WIDTH, HEIGHT)


def test_exact_title_beats_longer_substring_match(vdisplay, tk_window) -> None:
    tk_window("Rally 3", x=0, y=0)
    tk_window("Rally 3 Settings", x=400, y=300)
    assert find_window("Rally 3", vdisplay.name).region.left == 0


def test_list_windows_gives_titles_and_client_areas(vdisplay, tk_window) -> None:
    tk_window("Gamma Loop 1", x=10, y=20)
    tk_window("Delta Oval 1", x=500, y=400)
    windows = {w.title: w for w in list_windows(vdisplay.name)}
    assert windows["Gamma Loop 1"].region == Region(10, 20, WIDTH, HEIGHT)
    assert windows["Delta Oval 1"].region == Region(500, 400, WIDTH, HEIGHT)


def test_not_found_lists_existing_titles(vdisplay, tk_window) -> None:
    tk_window("Epsilon Speedway", x=0, y=0)
    tk_window("Zeta Hillclimb", x=300, y=0)
    with pytest.raises(WindowNotFoundError) as info:
        find_window("Monaco", vdisplay.name)
    text = str(info.value)
    assert "'Monaco'" in text
    assert "'Epsilon Speedway'" in text and "'Zeta Hillclimb'" in text


def test_region_follows_a_moved_window(vdisplay, tk_window) -> None:
    window = tk_window("Eta Moving 1", x=40, y=30)
    info = find_window(window.title, vdisplay.name)
    window.move(250, 160)
    assert window_region(info.id, vdisplay.name) == Region(250, 160, WIDTH, HEIGHT)


def test_closed_window_raises(vdisplay, tk_window) -> None:
    window = tk_window("Theta Closing 1")
    info = find_window(window.title, vdisplay.name)
    window.kill()
    with X11Connection(vdisplay.name) as conn:
        deadline = time.monotonic() + 5
        with pytest.raises(WindowClosedError, match="no longer exists"):
            # The server destroys a client's windows once it notices the disconnect.
            while time.monotonic() < deadline:
                conn.window_region(info.id)
                time.sleep(0.01)
    with pytest.raises(WindowNotFoundError):
        find_window(window.title, vdisplay.name)


def test_hidden_window_raises_hidden(vdisplay, tk_window) -> None:
    window = tk_window("Iota Hidden 1")
    info = find_window(window.title, vdisplay.name)
    window.send("hide")
    with pytest.raises(WindowHiddenError, match="not viewable"):
        window_region(info.id, vdisplay.name)
    assert window.title not in {w.title for w in list_windows(vdisplay.name)}


def test_reparented_window_reports_root_coordinates(vdisplay, tk_window) -> None:
    """A reparenting window manager puts the client inside a frame; report where it really is."""
    from Xlib import X
    from Xlib.display import Display

    window = tk_window("Kappa Framed 1", x=40, y=30)
    info = find_window(window.title, vdisplay.name)
    xdisplay = Display(vdisplay.name)
    try:
        root = xdisplay.screen().root
        frame = root.create_window(
            100, 80, WIDTH + 10, HEIGHT + 30, 0, X.CopyFromParent, background_pixel=0
        )
        frame.map()
        xdisplay.create_resource_object("window", info.id).reparent(frame, 5, 25)
        xdisplay.sync()

        assert window_region(info.id, vdisplay.name) == Region(105, 105, WIDTH, HEIGHT)
        found = find_window(window.title, vdisplay.name)
        assert found.id == info.id and found.region == Region(105, 105, WIDTH, HEIGHT)

        expected = expected_window_image()
        with ScreenCapture(window=window.title, display=vdisplay.name) as cap:
            # Tk repaints after the reparent's Expose; wait for that instead of racing it.
            deadline = time.monotonic() + 5
            image = cap.grab().image
            while not np.array_equal(image, expected) and time.monotonic() < deadline:
                image = cap.wait_next(timeout=0.5).image
        np.testing.assert_array_equal(image, expected)
    finally:
        xdisplay.close()


def test_missing_python_xlib_names_the_extra(
    vdisplay, tk_window, monkeypatch: pytest.MonkeyPatch
) -> None:
    window = tk_window()
    # A None entry makes `import Xlib` fail, as it does when python-xlib is not installed.
    monkeypatch.setitem(sys.modules, "Xlib", None)
    with pytest.raises(XlibMissingError, match=r"pip install 'pixeldrive\[x11\]'"):
        find_window(window.title, vdisplay.name)
    with pytest.raises(XlibMissingError, match="python-xlib"):
        ScreenCapture(window=window.title, display=vdisplay.name)
    # Capturing a plain region never needs python-xlib.
    with ScreenCapture(region=Region(40, 30, WIDTH, HEIGHT), display=vdisplay.name) as cap:
        np.testing.assert_array_equal(cap.grab().image, expected_window_image())
