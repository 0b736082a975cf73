"""The pixel road follower on synthetic frames with answers worked out by hand."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from road_frames import ASPHALT, HORIZON, H, W, perspective, synthetic

from pixeldrive.config import ConfigError
from pixeldrive.games import validate_profile
from pixeldrive.road_follower import RoadFollower, RoadFollowerConfig, road_mask, run_around


def test_the_road_mask_keeps_asphalt_and_drops_grass_and_sky() -> None:
    frame = synthetic(lambda y: 320, perspective)
    mask = road_mask(frame, RoadFollowerConfig())
    assert mask[400, 320] and mask[300, 320]
    assert not mask[400, 5] and not mask[100, 320]


def test_run_around_picks_the_run_under_the_seed_else_the_nearest() -> None:
    row = np.zeros(20, bool)
    row[2:6] = True
    row[10:18] = True
    assert run_around(row, 12, 2) == (10, 17)
    assert run_around(row, 7, 2) == (2, 5)  # 7 is 2 from 5, 3 from 10
    assert run_around(row, 7, 5) == (10, 17)  # the short run is noise
    assert run_around(np.zeros(5, bool), 2, 1) is None


def test_a_centred_straight_road_steers_straight_at_full_target_speed() -> None:
    cfg = RoadFollowerConfig()
    action, info = RoadFollower(cfg).act(synthetic(lambda y: 320, perspective), 0.0)
    assert abs(info["near"]) < 0.01 and abs(float(action[0])) < 0.02
    assert info["length"] > 0.9  # the road reaches the horizon
    assert info["target"] == pytest.approx(cfg.max_speed, abs=1)
    assert action[1] == pytest.approx(1.0) and action[2] == 0.0  # 0 km/h: full throttle


def test_a_road_offset_left_steers_left_by_kp_times_the_offset() -> None:
    # centre at x=220: (220 - 320) / 320 = -0.3125 half-widths, no heading (a straight road)
    # and no derivative on the first frame, so steer = 1.2 * -0.3125 = -0.375
    cfg = RoadFollowerConfig(kp=1.2, kh=1.5, kd=0.5)
    action, info = RoadFollower(cfg).act(synthetic(lambda y: 220, perspective), 50.0)
    assert info["near"] == pytest.approx(-0.3125, abs=0.01)
    assert float(action[0]) == pytest.approx(-0.375, abs=0.015)
    mirrored = RoadFollower(cfg).act(synthetic(lambda y: 420, perspective), 50.0)[0]
    assert float(mirrored[0]) == pytest.approx(0.375, abs=0.015)


def test_a_sharp_bend_ahead_lowers_the_target_speed_and_steers_into_it() -> None:
    cfg = RoadFollowerConfig(max_speed=130, min_speed=50, bend_slow=0.5)
    straight = RoadFollower(cfg).act(synthetic(lambda y: 320, perspective), 100.0)[1]
    # straight up to row 320, then swinging right: at the far row (0.54 * 480 = 259) the centre
    # is 320 + 0.06 * 61^2 = 543, 0.70 half-widths right of the near rows' ~0: a bend past
    # `bend_slow`, so the target is the minimum speed
    bend_frame = synthetic(lambda y: 320 + 0.06 * max(0, 320 - y) ** 2, perspective)
    action, bend = RoadFollower(cfg).act(bend_frame, 100.0)
    assert bend["far"] == pytest.approx(0.70, abs=0.03) and abs(bend["near"]) < 0.01
    assert straight["target"] == pytest.approx(130, abs=1)
    assert bend["target"] == pytest.approx(50, abs=1)
    assert float(action[0]) == pytest.approx(1.0)  # into the bend, right: 1.5 * 0.7 capped
    assert action[1] == 0.0 and action[2] > 0.5  # 100 km/h is 50 over the bend's target


@pytest.mark.parametrize("speed, accel, brake", [
    (100.0, 1.0, 0.0),  # 30 under: 0.1 * 30 capped at 1
    (128.0, 0.2, 0.0),  # 2 under: 0.1 * 2
    (133.0, 0.0, 0.0),  # 3 over, within the 5 km/h margin: coast
    (140.0, 0.0, 0.25),  # 10 over: 0.05 * (10 - 5)
    (200.0, 0.0, 1.0),  # far over: full brake
])
def test_speed_is_held_with_throttle_and_brake(speed: float, accel: float, brake: float
                                               ) -> None:
    cfg = RoadFollowerConfig(max_speed=130, throttle_gain=0.1, brake_gain=0.05,
                             brake_margin=5)
    action, info = RoadFollower(cfg).act(synthetic(lambda y: 320, perspective), speed)
    assert info["target"] == pytest.approx(130, abs=0.5)
    assert float(action[1]) == pytest.approx(accel, abs=0.05)
    assert float(action[2]) == pytest.approx(brake, abs=0.03)


def test_no_road_under_the_car_slows_down_and_flags_it() -> None:
    frame = synthetic(lambda y: 320, lambda y: 0)  # all grass
    action, info = RoadFollower().act(frame, 120.0)
    assert info["offroad"] == 1 and action[1] == 0.0 and action[2] > 0.0


@pytest.mark.parametrize("section, field", [
    ({"far_row": 0.8, "near_row": 0.7}, "far_row"),
    ({"min_value": 200, "max_value": 100}, "min_value"),
    ({"kpp": 1.0}, "kpp"),
    ({"max_saturation": 300}, "max_saturation"),
    ({"min_speed": 150, "max_speed": 100}, "min_speed"),
    ({"horizon_row": 0.6, "far_row": 0.55}, "horizon_row"),
    ({"line_hue": [40, 15]}, "line_hue"),
    ({"road_spread": -1.0}, "road_spread"),
])
def test_bad_road_follower_fields_are_named(section: dict, field: str) -> None:
    with pytest.raises(ConfigError, match=rf"road_follower.*{field}"):
        validate_profile({"name": "g", "window": "G", "road_follower": section}, "g.yaml")


def test_a_profile_road_follower_section_reaches_the_controller() -> None:
    profile = validate_profile({"name": "g", "window": "G",
                                "road_follower": {"kp": 2.0, "max_speed": 90}}, "g.yaml")
    assert profile.road_follower is not None
    assert RoadFollower(profile.road_follower).config.kp == 2.0
    assert validate_profile({"name": "g", "window": "G"}).road_follower is None


YELLOW = (230, 200, 30)  # an edge line: OpenCV hue ~26, saturated, bright


def lined(left: Callable[[int], float], right: Callable[[int], float], apron: bool
          ) -> np.ndarray:
    """Grass below the horizon, asphalt between 6-pixel yellow lines starting at `left(y)`
    and ending at `right(y)`; with `apron`, gray asphalt also beyond the right line to the
    picture's edge (a pit apron or run-off that looks like road)."""
    frame = synthetic(lambda y: 320, lambda y: 0)
    xs = np.arange(W)
    for y in range(HORIZON, H):
        a, b = left(y), right(y)
        frame[y, (xs >= a) & (xs < b)] = ASPHALT
        if apron:
            frame[y, xs >= b] = ASPHALT
        frame[y, (xs >= a) & (xs < a + 6)] = YELLOW
        frame[y, (xs >= b - 6) & (xs < b)] = YELLOW
    return frame


def test_an_apron_beyond_the_edge_line_does_not_pull_the_centre() -> None:
    # the road: lines at x=170 and x=470 on every row, centred on 320; gray beyond the right
    # line to the edge. Without the lines the road's run goes on to x=639 (centre ~405)
    cfg = RoadFollowerConfig()
    frame = lined(lambda y: 170, lambda y: 470, apron=True)
    _, blind = RoadFollower(cfg.model_copy(update={"edge_lines": False})).act(frame, 50.0)
    action, seen = RoadFollower(cfg).act(frame, 50.0)
    assert blind["near"] > 0.2  # pulled right, towards the apron
    assert seen["near"] == pytest.approx(0.0, abs=0.02)
    assert abs(float(action[0])) < 0.03


def test_two_edge_lines_measure_the_width_prior() -> None:
    # lines 6 px wide at 120 and 520 (outer edges): the road's run is 126..513 after the
    # lines (widened by line_px 3 to 119..126 and 513..520), 388 px; at the nearest row
    # (y = int(0.72 * 480) = 345, 345/480 - 0.5 = 0.21875 below the horizon) that is
    # 388 / 640 / 0.21875 = 2.77, the first row's measure, which later rows of the same width
    # (further up: larger) move by at most spread_rate of their difference, and only when
    # within 0.5-2x; the prior ends between 2.77 and 2.77 * 2
    follower = RoadFollower(RoadFollowerConfig(spread_rate=0.2))
    follower.act(lined(lambda y: 120, lambda y: 520, apron=False), 50.0)
    assert follower.spread is not None and 2.7 < follower.spread < 5.6
    follower.reset()
    assert follower.spread is None


def test_one_edge_line_and_the_width_prior_place_the_centre() -> None:
    # only the left line is in the picture (x=100..105, widened to 99..106): the road runs
    # from 107 to the picture's right edge. With road_spread 4, row y is expected to be
    # 4 * (y/480 - 0.5) * 640 px wide, so its centre is 107 + half of that. The nearest three
    # rows are y = 345, 332, 320 (linspace 0.72*480 .. 0.54*480 in 8, truncated)
    # and the farthest y = 259. Steer: kp * near + kh * (far - near), no derivative yet.
    cfg = RoadFollowerConfig(road_spread=4.0, kp=1.2, kh=1.5)
    frame = lined(lambda y: 100, lambda y: W + 10, apron=False)
    action, seen = RoadFollower(cfg).act(frame, 50.0)

    def offset(y: int) -> float:
        return (107 + 4 * (y / 480 - 0.5) * 640 / 2 - 320) / 320

    near = float(np.mean([offset(y) for y in (345, 332, 320)]))  # ~0.12: right of the middle
    far = offset(259)  # ~-0.51: the road's left edge converges towards the middle
    assert seen["near"] == pytest.approx(near, abs=0.01)
    assert seen["far"] == pytest.approx(far, abs=0.01)
    assert float(action[0]) == pytest.approx(1.2 * near + 1.5 * (far - near), abs=0.02)
