import math

import numpy as np
import pytest

from pixeldrive.reward.geometry import (
    SIM_CHASE,
    BirdsEye,
    GroundGrid,
    PinholeCamera,
    PointsCamera,
    ViewMask,
    as_gray,
    prepare,
    working_size,
)
from pixeldrive.sim import Camera, CameraSpec
from pixeldrive.sim.render import _perspective_rays


@pytest.mark.parametrize("spec,size", [
    (CameraSpec.preset("chase"), (128, 128)),
    (CameraSpec.preset("chase"), (480, 360)),
    (CameraSpec(height=3.0), (96, 64)),
    (CameraSpec.preset("driver"), (160, 120)),
])
def test_pinhole_matches_sim_renderer(spec, size):
    ours = PinholeCamera.from_spec(spec).image_to_ground(*size)
    np.testing.assert_allclose(ours, _perspective_rays(spec, *size), atol=1e-12)


def test_project_inverts_image_to_ground():
    cam = PinholeCamera(height=3.0, pitch_deg=15.0)
    pts = np.array([[0.0, 0.0, 0.0], [10.0, 3.0, 0.0], [25.0, -6.0, 0.0]])
    px = cam.project(128, 96, pts)
    h = cam.image_to_ground(128, 96) @ np.c_[px, np.ones(3)].T
    np.testing.assert_allclose((h[:2] / h[2]).T, pts[:, :2], atol=1e-9)


def test_points_camera_recovers_a_pinhole_homography():
    w, h = 200, 150
    ground = np.array([[0.0, 4.0], [0.0, -4.0], [20.0, 6.0], [20.0, -6.0], [8.0, 0.0]])
    px = SIM_CHASE.project(w, h, np.c_[ground, np.zeros(len(ground))])
    frac = (px + 0.5) / np.array([w, h])
    pc = PointsCamera(tuple(map(tuple, frac)), tuple(map(tuple, ground)))
    a, b = pc.image_to_ground(w, h), SIM_CHASE.image_to_ground(w, h)
    np.testing.assert_allclose(a / a[2, 2], b / b[2, 2], rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="at least 4"):
        PointsCamera(((0.0, 0.0),) * 3, ((0.0, 0.0),) * 3)


def test_default_mask_covers_the_sim_car_sprite():
    cam = Camera(CameraSpec.preset("chase"), 128, 128, 1)
    r0, r1, c0, c1 = cam.sprite_box
    sprite = np.zeros((128, 128), bool)
    sprite[r0:r1, c0:c1] = cam.sprite_mask
    mask = ViewMask().excluded(SIM_CHASE, 128, 128).astype(bool)
    assert mask[sprite].all()
    # and not much else: the mask is the sprite plus its margin, not half the frame
    assert mask.sum() < 2.5 * sprite.sum()


def test_mask_rectangles_scale_with_the_frame():
    m = ViewMask(rects=((0.0, 0.0, 0.25, 0.1),), car_box=None, margin=0)
    a = m.excluded(SIM_CHASE, 128, 128)
    b = m.excluded(SIM_CHASE, 256, 256)
    assert a.sum() == 32 * 13 and b[:26, :64].all() and b.sum() == 64 * 26


def test_birds_eye_is_metric():
    be = BirdsEye(SIM_CHASE, 128, 128, GroundGrid(-6.0, 24.0, 14.0, 0.1))
    assert 0 < be.ground_rows < 64
    # a ground point and the grid pixel the warp puts it at agree
    g = np.array([[5.0, 2.0], [-3.0, -4.0]])
    px = SIM_CHASE.project(128, 128, np.c_[g, np.zeros(2)])
    x, y = be.pixels_to_ground(px[:, 0], px[:, 1])
    np.testing.assert_allclose(np.c_[x, y], g, atol=1e-9)
    cols, rows = be.grid.ground_to_pixel(g[:, 0], g[:, 1])
    hmap = be.to_image @ np.c_[cols, rows, np.ones(2)].T
    np.testing.assert_allclose((hmap[:2] / hmap[2]).T, px, atol=1e-6)
    # the car's own patch of ground is hidden by its body: not valid
    c, r = be.grid.ground_to_pixel(np.array([0.0]), np.array([0.0]))
    assert not be.valid[int(r[0]), int(c[0])]


@pytest.mark.parametrize("bad,match", [
    (np.zeros((32, 32), np.float32), "uint8"),
    (np.zeros((32,), np.uint8), "HxW gray or HxWx3 RGB"),
    (np.zeros((2, 32, 32, 3), np.uint8), "HxW gray or HxWx3 RGB"),
    (np.zeros((32, 32, 2), np.uint8), "HxW gray or HxWx3 RGB"),
    (np.zeros((8, 8), np.uint8), "at least 16x16"),
    ([[1, 2], [3, 4]], "numpy array"),
])
def test_bad_frames_raise_naming_the_expected_form(bad, match):
    with pytest.raises(ValueError, match=match):
        as_gray(bad)


def test_frames_are_scaled_to_the_working_width():
    assert working_size((360, 480), 128) == (128, 96)
    assert working_size((84, 84), 128) == (84, 84)
    rgb = np.zeros((360, 480, 3), np.uint8)
    rgb[..., 0] = 255
    g = prepare(rgb, 128)
    assert g.shape == (96, 128) and g.dtype == np.uint8
    assert abs(int(g[50, 50]) - round(0.299 * 255)) <= 1
    assert math.isclose(float(prepare(np.full((40, 40, 4), 7, np.uint8), 128).mean()), 7.0)
