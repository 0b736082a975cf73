"""ScreenCapture on the virtual display: exact pixels, duplicates, pacing, window tracking."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from capture_testlib import HEIGHT, WIDTH, expected_window_image, hex_rgb
from pixeldrive.capture import (
    CaptureError,
    Region,
    RegionOutsideScreenError,
    ScreenCapture,
    WindowClosedError,
    WindowNotFoundError,
)


def test_window_capture_is_pixel_exact_rgb(vdisplay, tk_window) -> None:
    window = tk_window(x=40, y=30)
    with ScreenCapture(window=window.title, display=vdisplay.name) as cap:
        frame = cap.grab()
    image = frame.image
    assert image.shape == (HEIGHT, WIDTH, 3) and image.dtype == np.uint8
    assert image.flags["C_CONTIGUOUS"]
    assert frame.region == Region(40, 30, WIDTH, HEIGHT)
    # Spot checks in RGB order: a BGR mix-up turns red into blue and orange into azure.
    assert tuple(image[10, 10]) == (255, 0, 0)
    assert tuple(image[10, 150]) == (0, 255, 0)
    assert tuple(image[100, 10]) == (0, 0, 255)
    assert tuple(image[100, 150]) == (255, 128, 0)
    assert tuple(image[25, 30]) == (16, 32, 48)
    np.testing.assert_array_equal(image, expected_window_image())


def test_region_capture_matches_sub_array(vdisplay, tk_window) -> None:
    tk_window(x=40, y=30)
    sub = expected_window_image()[20:60, 50:110]
    with ScreenCapture(region=Region(40 + 50, 30 + 20, 60, 40), display=vdisplay.name) as cap:
        np.testing.assert_array_equal(cap.grab().image, sub)
    with ScreenCapture(region="90,50,60,40", display=vdisplay.name) as cap:
        np.testing.assert_array_equal(cap.grab().image, sub)


def test_window_crop_is_in_client_coordinates(vdisplay, tk_window) -> None:
    window = tk_window(x=120, y=90)
    sub = expected_window_image()[20:60, 50:110]
    with ScreenCapture("50,20,60,40", window=window.title, display=vdisplay.name) as cap:
        frame = cap.grab()
    assert frame.region == Region(170, 110, 60, 40)
    np.testing.assert_array_equal(frame.image, sub)
    with pytest.raises(RegionOutsideScreenError, match="client area"):
        ScreenCapture("150,100,60,60", window=window.title, display=vdisplay.name)


def test_default_captures_the_whole_virtual_screen(vdisplay, tk_window) -> None:
    tk_window(x=40, y=30)
    with ScreenCapture(display=vdisplay.name) as cap:
        image = cap.grab().image
    assert image.shape == (600, 800, 3)
    np.testing.assert_array_equal(image[30 : 30 + HEIGHT, 40 : 40 + WIDTH], expected_window_image())


def test_region_outside_screen_is_refused(vdisplay) -> None:
    with pytest.raises(RegionOutsideScreenError) as info:
        ScreenCapture(region="700,500,200,200", display=vdisplay.name)
    text = str(info.value)
    assert "700,500,200,200" in text and "800x600" in text


def test_window_not_found_lists_titles(vdisplay, tk_window) -> None:
    window = tk_window()
    with pytest.raises(WindowNotFoundError, match=window.title):
        ScreenCapture(window="No Such Game", display=vdisplay.name)


def test_duplicates_until_the_window_changes(vdisplay, tk_window) -> None:
    window = tk_window()
    with ScreenCapture(window=window.title, display=vdisplay.name) as cap:
        first, second = cap.grab(), cap.grab()
        assert not first.duplicate and second.duplicate
        assert (first.index, second.index) == (0, 1)
        assert second.timestamp > first.timestamp
        window.fill("#00ffff")
        changed = cap.grab()
        assert not changed.duplicate
        assert (changed.image == hex_rgb("#00ffff")).all()
        assert cap.grab().duplicate
        assert cap.stats().duplicates == 2


def test_wait_next_returns_the_changed_frame(vdisplay, tk_window) -> None:
    window = tk_window()
    with ScreenCapture(window=window.title, display=vdisplay.name) as cap:
        cap.grab()
        timer = threading.Timer(0.1, window.fill, args=("#abcdef",))
        start = time.monotonic()
        timer.start()
        frame = cap.wait_next(timeout=5.0)
        elapsed = time.monotonic() - start
        timer.join()
    assert not frame.duplicate
    assert (frame.image == hex_rgb("#abcdef")).all()
    assert 0.05 <= elapsed < 2.0


def test_wait_next_times_out_on_a_static_window(vdisplay, tk_window) -> None:
    window = tk_window()
    for fps in (None, 100.0):
        with ScreenCapture(window=window.title, display=vdisplay.name, fps=fps) as cap:
            cap.grab()
            start = time.monotonic()
            frame = cap.wait_next(timeout=0.2)
            elapsed = time.monotonic() - start
        assert frame.duplicate
        assert 0.18 <= elapsed < 0.5, (fps, elapsed)


def test_pacing_at_50_fps(vdisplay, tk_window) -> None:
    window = tk_window()
    with ScreenCapture(window=window.title, display=vdisplay.name, fps=50) as cap:
        start = time.monotonic()
        frames = [cap.grab() for _ in range(10)]
        elapsed = time.monotonic() - start
        stats = cap.stats()
    assert 0.18 <= elapsed <= 0.3, elapsed
    gaps = np.diff([f.timestamp for f in frames])
    assert gaps.min() >= 0.019, gaps
    assert stats.achieved_fps is not None and 45 <= stats.achieved_fps <= 51
    assert stats.overruns == 0 and stats.target_fps == 50


def test_slow_caller_counts_overruns_without_bursting(vdisplay) -> None:
    with ScreenCapture(region="0,0,64,64", display=vdisplay.name, fps=100) as cap:
        cap.grab()
        for _ in range(4):
            time.sleep(0.03)
            cap.grab()
        assert cap.overruns == 4
        # After the stalls the schedule restarts instead of firing catch-up grabs back to back.
        frames = [cap.grab() for _ in range(3)]
    assert np.diff([f.timestamp for f in frames]).min() >= 0.009


def test_moved_window_is_followed(vdisplay, tk_window) -> None:
    window = tk_window(x=40, y=30)
    with ScreenCapture(window=window.title, display=vdisplay.name, refresh_every=2) as cap:
        cap.grab()
        window.move(400, 300)
        frames = [cap.grab() for _ in range(3)]
    assert frames[-1].region == Region(400, 300, WIDTH, HEIGHT)
    assert cap.window is not None and cap.window.region == Region(400, 300, WIDTH, HEIGHT)
    np.testing.assert_array_equal(frames[-1].image, expected_window_image())


def test_window_moved_partly_off_screen_raises(vdisplay, tk_window) -> None:
    window = tk_window(x=40, y=30)
    with ScreenCapture(window=window.title, display=vdisplay.name, refresh_every=1) as cap:
        cap.grab()
        window.move(700, 500)
        with pytest.raises(RegionOutsideScreenError) as info:
            cap.grab()
    text = str(info.value)
    assert window.title in text and "800x600" in text and "700,500,200,150" in text


def test_window_closed_mid_run_raises(vdisplay, tk_window) -> None:
    window = tk_window()
    with ScreenCapture(window=window.title, display=vdisplay.name, refresh_every=3) as cap:
        for _ in range(5):
            cap.grab()
        window.kill()
        deadline = time.monotonic() + 5
        with pytest.raises(WindowClosedError, match=window.title):
            while time.monotonic() < deadline:
                cap.grab()
                time.sleep(0.005)


def test_grabs_from_several_threads(vdisplay, tk_window) -> None:
    window = tk_window()
    expected = expected_window_image()
    errors: list[BaseException] = []
    indices: list[int] = []
    lock = threading.Lock()

    with ScreenCapture(window=window.title, display=vdisplay.name, refresh_every=1) as cap:

        def worker() -> None:
            try:
                for _ in range(20):
                    frame = cap.grab()
                    np.testing.assert_array_equal(frame.image, expected)
                    with lock:
                        indices.append(frame.index)
            except BaseException as exc:
                errors.append(exc)

        threads = [threading.Thread(target=worker) for _ in range(3)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=30)
    assert not errors, errors
    assert sorted(indices) == list(range(60))


def test_closed_capture_refuses_to_grab(vdisplay) -> None:
    cap = ScreenCapture(region="0,0,8,8", display=vdisplay.name)
    cap.grab()
    cap.close()
    cap.close()
    with pytest.raises(CaptureError, match="closed"):
        cap.grab()


def test_bad_arguments(vdisplay) -> None:
    with pytest.raises(ValueError, match="fps"):
        ScreenCapture(region="0,0,8,8", display=vdisplay.name, fps=0)
    with pytest.raises(ValueError, match="refresh_every"):
        ScreenCapture(region="0,0,8,8", display=vdisplay.name, refresh_every=0)
