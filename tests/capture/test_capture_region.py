"""Region parsing and validation; pure, except monitor lookup on the virtual display."""

from __future__ import annotations

import pytest
from pixeldrive.capture import (
    Region,
    RegionError,
    RegionOutsideScreenError,
    list_monitors,
    screen_region,
)

MONITORS = [
    {"left": 0, "top": 0, "width": 3840, "height": 1080},
    {"left": 0, "top": 0, "width": 1920, "height": 1080},
    {"left": 1920, "top": 0, "width": 1920, "height": 1080},
]


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("10,20,30,40", Region(10, 20, 30, 40)),
        (" 10 , 20,30 ,40 ", Region(10, 20, 30, 40)),
        ("0,0,1,1", Region(0, 0, 1, 1)),
        ("-5,7,100,50", Region(-5, 7, 100, 50)),
        ("monitor:0", Region(0, 0, 3840, 1080)),
        ("monitor:1", Region(0, 0, 1920, 1080)),
        ("Monitor : 2", Region(1920, 0, 1920, 1080)),
    ],
)
def test_parse_good(spec: str, expected: Region) -> None:
    assert Region.parse(spec, MONITORS) == expected


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("10,20,30", "x,y,w,h"),
        ("10,20,30,40,50", "x,y,w,h"),
        ("", "x,y,w,h"),
        ("a,b,c,d", "integers"),
        ("1.5,0,10,10", "integers"),
        ("10,20,0,40", "positive"),
        ("10,20,30,-1", "positive"),
        ("monitor:", "integer"),
        ("monitor:one", "integer"),
        ("monitor:3", "No monitor 3"),
        ("monitor:-1", "No monitor -1"),
    ],
)
def test_parse_bad(spec: str, message: str) -> None:
    with pytest.raises(RegionError, match=message) as info:
        Region.parse(spec, MONITORS)
    assert repr(spec) in str(info.value) or "positive" in message


def test_unknown_monitor_lists_available_ones() -> None:
    with pytest.raises(RegionError) as info:
        Region.parse("monitor:7", MONITORS)
    text = str(info.value)
    assert "monitor:1 = 0,0,1920,1080" in text and "monitor:2 = 1920,0,1920,1080" in text


def test_region_values_are_checked() -> None:
    with pytest.raises(RegionError):
        Region(0, 0, 0, 10)
    with pytest.raises(RegionError):
        Region(0.5, 0, 10, 10)  # type: ignore[arg-type]
    with pytest.raises(RegionError):
        Region(True, 0, 10, 10)


def test_edges_offset_and_str_round_trip() -> None:
    region = Region(10, 20, 30, 40)
    assert (region.right, region.bottom, region.size) == (40, 60, (30, 40))
    assert region.offset(5, -5) == Region(15, 15, 30, 40)
    assert Region.parse(str(region)) == region
    assert region.as_monitor() == {"left": 10, "top": 20, "width": 30, "height": 40}


def test_inside_screen_passes_edges_included() -> None:
    screen = Region(0, 0, 800, 600)
    assert Region(0, 0, 800, 600).check_within(screen) == Region(0, 0, 800, 600)
    assert Region(799, 599, 1, 1).check_within(screen) == Region(799, 599, 1, 1)


@pytest.mark.parametrize(
    ("region", "problem"),
    [
        (Region(700, 500, 200, 200), "right edge 900 > 800"),
        (Region(0, 550, 10, 51), "bottom edge 601 > 600"),
        (Region(-1, 0, 10, 10), "left edge -1 < 0"),
        (Region(0, -3, 10, 10), "top edge -3 < 0"),
        (Region(900, 700, 10, 10), "right edge 910 > 800"),
    ],
)
def test_outside_screen_message_gives_region_and_screen(region: Region, problem: str) -> None:
    with pytest.raises(RegionOutsideScreenError) as info:
        region.check_within(Region(0, 0, 800, 600))
    text = str(info.value)
    assert str(region) in text
    assert "800x600" in text
    assert problem in text


def test_monitors_of_the_virtual_display(vdisplay) -> None:
    monitors = list_monitors(vdisplay.name)
    assert Region.from_monitor(monitors[0]) == Region(0, 0, 800, 600)
    assert Region.parse("monitor:0", display=vdisplay.name) == Region(0, 0, 800, 600)
    assert Region.parse("monitor:1", display=vdisplay.name) == Region(0, 0, 800, 600)
    assert screen_region(vdisplay.name) == Region(0, 0, 800, 600)
    with pytest.raises(RegionError, match="No monitor 5"):
        Region.parse("monitor:5", display=vdisplay.name)
