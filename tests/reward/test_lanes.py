import math

import cv2
import numpy as np
import pytest
from reward_frames import ground_canvas, project_canvas, road_canvas, sim_pose

from pixeldrive.reward import LaneDetector, LaneSettings, PinholeCamera, RoadModel, ViewMask
from pixeldrive.sim import Camera, CameraSpec, get_scene


@pytest.fixture(scope="module")
def detector():
    return LaneDetector()


@pytest.mark.parametrize("track_pos,angle", [
    (0.0, 0.0), (0.45, 0.12), (-0.6, -0.2), (0.85, 0.35), (-0.3, 0.5), (1.6, -0.15),
])
def test_drawn_road_gives_its_offset_and_angle_back(detector, track_pos, angle):
    e = detector.detect(project_canvas(road_canvas(track_pos, angle)))
    assert e.confidence > 0.6
    assert e.track_pos == pytest.approx(track_pos, abs=0.03)
    assert e.angle == pytest.approx(angle, abs=math.radians(1.0))
    assert e.lines >= 2


def test_sign_conventions_match_the_sim(detector):
    # left of the centre and pointing left: both positive, as in info["track_pos"/"angle"]
    e = detector.detect(project_canvas(road_canvas(0.5, 0.2)))
    assert e.track_pos > 0.4 and e.angle > 0.15
    e = detector.detect(project_canvas(road_canvas(-0.5, -0.2)))
    assert e.track_pos < -0.4 and e.angle < -0.15


@pytest.mark.parametrize("s,lateral,heading,tol_deg", [
    # on the straights (the oval is 737 m round)
    (30.0, 0.0, 0.0, 1.0), (250.0, -3.5, -0.25, 1.0), (420.0, 1.0, 0.3, 1.0),
    (700.0, 7.0, -0.2, 1.5),
    # in the curbed 60 m corners: curbs merge with the edge lines in the distance
    (120.0, 2.5, 0.1, 3.0), (520.0, -2.0, 0.05, 3.0), (140.0, -1.5, 0.15, 3.0),
])
def test_sim_frames_at_known_poses(oval, chase_cam, detector, s, lateral, heading, tol_deg):
    pose, truth = sim_pose(oval, s, lateral, heading)
    e = detector.detect(chase_cam.render(*pose))
    assert e.confidence > 0.5
    assert e.track_pos == pytest.approx(truth.track_pos, abs=0.05)
    assert e.angle == pytest.approx(truth.angle, abs=math.radians(tol_deg))


def test_curved_generated_track_and_rgb_at_another_size():
    scene = get_scene(7)
    tr = scene.track
    cam = Camera(CameraSpec.preset("chase"), 320, 240, 3)
    cam.set_texture(scene.texture, scene.rgb_pyramid)
    i = int(np.abs(tr.curvature).argmax())  # the tightest corner
    det = LaneDetector()
    for lateral, heading in ((0.0, 0.0), (2.0, 0.15), (-2.0, -0.1)):
        pose, truth = sim_pose(scene, i * tr.ds, lateral, heading)
        e = det.detect(cam.render(*pose))
        assert e.confidence > 0.5
        assert e.track_pos == pytest.approx(truth.track_pos, abs=0.08)
        assert e.angle == pytest.approx(truth.angle, abs=math.radians(3.0))


def test_other_camera_height_needs_its_geometry(oval):
    spec = CameraSpec(height=3.0)
    cam = Camera(spec, 128, 128, 1)
    cam.set_texture(oval.texture, oval.gray_pyramid)
    pose, truth = sim_pose(oval, 20.0, 2.0, 0.2)
    frame = cam.render(*pose)
    told = LaneDetector(PinholeCamera(height=3.0)).detect(frame)
    assert told.track_pos == pytest.approx(truth.track_pos, abs=0.05)
    assert told.angle == pytest.approx(truth.angle, abs=math.radians(1.5))
    # the default geometry (4 m) misplaces every mark: the fit drifts off or loses heart
    wrong = LaneDetector().detect(frame)
    assert (abs(wrong.angle - truth.angle) > math.radians(5)
            or abs(wrong.track_pos - truth.track_pos) > 0.08 or wrong.confidence < 0.5)


@pytest.mark.parametrize("name", ["flat", "noise", "grass", "sky", "sim_grass"])
def test_frames_without_a_road_get_low_confidence(detector, oval, name):
    rng = np.random.default_rng(3)
    if name == "flat":
        frame = np.full((128, 128), 90, np.uint8)
    elif name == "noise":
        frame = rng.integers(0, 256, (128, 128)).astype(np.uint8)
    elif name == "grass":
        frame = project_canvas(ground_canvas(5))
    elif name == "sky":
        frame = np.tile(np.linspace(120, 230, 128).astype(np.uint8)[:, None], (1, 128))
    else:
        # far out on the sim's grass, facing away from the track
        cam = Camera(CameraSpec.preset("chase"), 128, 128, 1)
        cam.set_texture(oval.texture, oval.gray_pyramid)
        tr = oval.track
        p, n = tr.points[300], tr.normals[300]
        out = p + n * 45.0
        frame = cam.render(float(out[0]), float(out[1]), math.atan2(n[1], n[0]))
    e = detector.detect(frame)
    assert e.confidence < 0.2


def test_a_road_brighter_than_its_verge_is_configured_in_the_road_model():
    frame = project_canvas(road_canvas(0.3, 0.1, road_value=170))
    assert LaneDetector().detect(frame).confidence < 0.5
    e = LaneDetector(road=RoadModel(contrast="brighter")).detect(frame)
    assert e.confidence > 0.6
    assert e.track_pos == pytest.approx(0.3, abs=0.03)
    e = LaneDetector(road=RoadModel(contrast=None)).detect(frame)
    assert e.confidence > 0.6


def test_road_model_rejects_bad_settings():
    with pytest.raises(ValueError, match="same length"):
        RoadModel(line_offsets=(0.0, 1.0), line_weights=(1.0,))
    with pytest.raises(ValueError, match="contrast"):
        RoadModel(contrast="green")


def test_hud_overlay_is_masked_out():
    clean = project_canvas(road_canvas(-0.35, 0.15))
    hud = clean.copy()
    # a speed read-out and a bright bar across the lower left of the ground
    cv2.rectangle(hud, (2, 96), (60, 126), 15, -1)
    cv2.putText(hud, "187", (6, 120), cv2.FONT_HERSHEY_SIMPLEX, 0.7, 255, 2)
    cv2.rectangle(hud, (0, 86), (70, 90), 255, -1)
    mask = ViewMask(rects=((0.0, 86 / 128, 70 / 128, 1.0),))
    ref = LaneDetector().detect(clean)
    got = LaneDetector(mask=mask).detect(hud)
    assert got.confidence > 0.5
    assert got.track_pos == pytest.approx(ref.track_pos, abs=0.02)
    assert got.angle == pytest.approx(ref.angle, abs=math.radians(0.5))


def test_a_road_without_paint_is_found_by_its_edges():
    bare = RoadModel(line_offsets=(), line_weights=(), edges=((5.0, 1), (-5.0, -1)))
    det = LaneDetector(road=bare, settings=LaneSettings(
        marks={"edge_threshold": 3.0, "edge_texture_factor": 2.0}))
    for track_pos, angle in ((0.0, 0.0), (0.4, 0.15), (-0.5, -0.2), (0.8, 0.3)):
        e = det.detect(project_canvas(road_canvas(track_pos, angle, lines=False)))
        assert e.confidence > 0.6 and e.lines == 0 and e.edges == 2
        assert e.track_pos == pytest.approx(track_pos, abs=0.03)
        assert e.angle == pytest.approx(angle, abs=math.radians(1.0))
    # with thresholds this low, grass alone offers an edge or two: never enough to be used
    assert det.detect(project_canvas(ground_canvas(4))).confidence < 0.5
