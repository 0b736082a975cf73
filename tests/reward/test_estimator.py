import dataclasses
import math

import numpy as np
import pytest
from reward_frames import ground_canvas, project_canvas, road_canvas, sim_pose

from pixeldrive.reward import (
    Estimate,
    LaneEstimate,
    PinholeCamera,
    RewardEstimator,
    progress_formula,
    torcs_formula,
)
from pixeldrive.sim import Camera, CameraSpec, RaceSim


def test_public_entry_point_and_frozen_estimate(chase_cam, oval):
    est = RewardEstimator()
    est.reset()
    pose, truth = sim_pose(oval, 30.0, 1.5, 0.1)
    e = est.update(chase_cam.render(*pose))
    assert isinstance(e, Estimate)
    for name in ("speed", "track_pos", "angle", "confidence", "reward", "off_road", "stuck"):
        assert hasattr(e, name)
    with pytest.raises(dataclasses.FrozenInstanceError):
        e.speed = 1.0
    assert e.track_pos == pytest.approx(truth.track_pos, abs=0.05)
    assert e.angle == pytest.approx(truth.angle, abs=math.radians(1.5))
    assert 0.5 < e.confidence <= 1.0 and e.lane_seen


def test_stuck_fires_after_exactly_n_quiet_frames():
    frame = project_canvas(road_canvas(0.0, 0.0))
    est = RewardEstimator(stuck_frames=5)
    flags = [est.update(frame).stuck for _ in range(7)]
    assert flags == [False] * 4 + [True] * 3
    # moving again clears the count
    canvas = road_canvas(0.0, 0.0)
    e = est.update(project_canvas(canvas, pose=(1.5, 0.0, 0.0)))
    assert e.speed > 5 and not e.stuck and e.quiet_frames == 0


def test_off_road_after_k_frames_and_its_penalty(oval, chase_cam):
    est = RewardEstimator(offroad_frames=3, offroad_penalty=20.0)
    pose, truth = sim_pose(oval, 30.0, 8.0, 0.0)
    assert truth.off_track
    out = [est.update(chase_cam.render(*pose)) for _ in range(4)]
    assert [e.off_road for e in out] == [False, False, True, True]
    assert out[0].track_pos > 1.0
    assert out[2].reward == -20.0 and out[0].reward != -20.0
    assert out[2].terminated


def test_default_reward_is_the_torcs_formula(oval, chase_cam):
    sim = RaceSim(oval.track)
    sim.reset(s=10.0, lateral=1.5, heading_offset=0.05, speed=12.0)
    for name, formula in (("torcs", torcs_formula), ("progress", progress_formula)):
        est = RewardEstimator(reward=name)
        sim.reset(s=10.0, lateral=1.5, heading_offset=0.05, speed=12.0)
        for _ in range(4):
            sim.step(0.0, 0.4, 0.0)
            c = sim.car
            e = est.update(chase_cam.render(c.x, c.y, c.heading))
        assert e.speed == pytest.approx(sim.car.speed, rel=0.05)
        assert e.reward == pytest.approx(formula(e.speed / 10.0, e.angle, e.track_pos))
        assert e.reward > 0
    est = RewardEstimator(reward=lambda v, a, p: 7.0)
    assert est.update(chase_cam.render(c.x, c.y, c.heading)).reward == 7.0


def test_any_frame_size_and_rgb(oval):
    pose, truth = sim_pose(oval, 250.0, -2.0, -0.15)
    big = Camera(CameraSpec.preset("chase"), 480, 360, 3)
    big.set_texture(oval.texture, oval.rgb_pyramid)
    e = RewardEstimator().update(big.render(*pose))
    assert e.confidence > 0.5
    assert e.track_pos == pytest.approx(truth.track_pos, abs=0.05)
    assert e.angle == pytest.approx(truth.angle, abs=math.radians(1.5))


@pytest.mark.parametrize("bad,match", [
    (np.zeros((64, 64), np.float32), "uint8"),
    (np.zeros((4, 64, 64), np.uint8), "HxW gray or HxWx3 RGB"),
    (np.zeros(64, np.uint8), "HxW gray or HxWx3 RGB"),
])
def test_bad_frames_raise(bad, match):
    with pytest.raises(ValueError, match=match):
        RewardEstimator().update(bad)


def test_turning_round_on_the_spot_reads_as_reversed(oval):
    cam = Camera(CameraSpec.preset("chase"), 128, 128, 1)
    cam.set_texture(oval.texture, oval.gray_pyramid)
    (x, y, h0), _ = sim_pose(oval, 30.0, 0.0, 0.0)
    est = RewardEstimator(terminate_on=("reversed",))
    step = math.radians(6.0)
    for i in range(37):
        e = est.update(cam.render(x, y, h0 + i * step))
        true = math.remainder(i * step, math.tau)
        # continuous through ±90°, where a lane fit alone cannot tell the two ways apart
        assert abs(math.remainder(e.angle - true, math.tau)) < math.radians(6.0), i
        assert e.reversed == (abs(true) > 0.75 * math.pi + 1e-9), i
        assert e.terminated == e.reversed
        assert e.speed < 1.0
    assert e.reversed and not e.off_road


def test_terminate_on_is_configurable(oval, chase_cam):
    pose, _ = sim_pose(oval, 30.0, 9.0, 0.0)
    frame = chase_cam.render(*pose)
    e = RewardEstimator(terminate_on=()).update(frame)
    assert e.off_road and not e.terminated
    e = RewardEstimator(terminate_on=("stuck",), stuck_frames=1).update(frame)
    assert e.stuck and e.terminated


def test_a_lone_inconsistent_fit_is_held_back(monkeypatch):
    frame = project_canvas(road_canvas(0.2, 0.0))
    est = RewardEstimator()
    for _ in range(3):
        e = est.update(frame)
    assert e.track_pos == pytest.approx(0.2, abs=0.03)
    real = est.lanes.detect
    fake = LaneEstimate(-0.6, 0.3, 0.0, 0.9, 3, 2, 0.1, 1.0)
    monkeypatch.setattr(est.lanes, "detect", lambda f: fake)
    got = [est.update(frame) for _ in range(3)]
    assert [g.lane_seen for g in got] == [False, False, True]
    assert got[0].track_pos == pytest.approx(0.2, abs=0.03)
    assert got[2].track_pos == pytest.approx(-0.6) and got[2].angle == pytest.approx(0.3)
    monkeypatch.setattr(est.lanes, "detect", real)


def test_no_road_keeps_the_last_place_and_says_so():
    est = RewardEstimator()
    road = project_canvas(road_canvas(-0.4, 0.1))
    e = est.update(road)
    grass = project_canvas(ground_canvas(2))
    g = est.update(grass)
    assert g.confidence < 0.2 and not g.lane_seen
    assert g.track_pos == pytest.approx(e.track_pos, abs=0.05)


def test_settings_are_checked():
    with pytest.raises(ValueError, match="reward"):
        RewardEstimator(reward="fastest")
    with pytest.raises(ValueError, match="terminate_on"):
        RewardEstimator(terminate_on=("crashed",))
    with pytest.raises(ValueError, match="offroad_frames"):
        RewardEstimator(offroad_frames=0)
    est = RewardEstimator(camera=CameraSpec(height=3.0))
    assert est.camera == PinholeCamera(height=3.0)


def test_a_game_profile_configures_it_with_plain_data(oval):
    # what a YAML profile's reward options hold: mappings, lists, strings and numbers
    opts = {"camera": {"height": 3.0, "pitch_deg": 20.0},
            "mask": {"rects": [[0.7, 0.85, 1.0, 1.0]], "car_box": [-2.2, 2.2, -0.95, 0.95,
                                                                  0.0, 1.0]},
            "road": {"half_width": 5.0, "line_offsets": [-4.65, 0.0, 4.65],
                     "line_weights": [1.0, 0.6, 1.0]},
            "speed_calibration": {"flow_scale": 1.0, "flow_bias": 0.0},
            "speedometer": {"region": [0.0, 0.0, 0.2, 0.1], "to_m_s": 0.44704},
            "terminate_on": ["off_road"], "stuck_frames": 30}
    est = RewardEstimator(**opts)
    assert est.camera == PinholeCamera(height=3.0)
    assert (0.7, 0.85, 1.0, 1.0) in est.mask.rects and (0.0, 0.0, 0.2, 0.1) in est.mask.rects
    assert est.road.line_offsets == (-4.65, 0.0, 4.65)
    assert est.speedometer.to_m_s == 0.44704 and est.terminate_on == ("off_road",)
    cam = Camera(CameraSpec(height=3.0), 128, 128, 1)
    cam.set_texture(oval.texture, oval.gray_pyramid)
    pose, truth = sim_pose(oval, 300.0, -1.5, 0.1)
    e = est.update(cam.render(*pose))
    assert e.track_pos == pytest.approx(truth.track_pos, abs=0.05)
    assert RewardEstimator(camera="driver").mask.car_box is None
    pts = RewardEstimator(camera={"image_points": [[0.2, 0.9], [0.8, 0.9], [0.4, 0.6],
                                                   [0.6, 0.6]],
                                  "ground_points": [[-4, 3], [-4, -3], [6, 3], [6, -3]]})
    assert pts.camera.image_points[0] == (0.2, 0.9)
