import numpy as np
import pytest

from pixeldrive.sim import Camera, CameraSpec, get_scene


@pytest.fixture(scope="module")
def scene():
    return get_scene("oval")


def _pose(scene, s):
    tr = scene.track
    i = int(s / tr.ds)
    return float(tr.points[i, 0]), float(tr.points[i, 1]), float(tr.headings[i])


@pytest.mark.parametrize("kind", ["chase", "driver", "topdown"])
def test_cameras_render_road_and_grass(scene, kind):
    cam = Camera(CameraSpec.preset(kind), 128, 128, 1)
    cam.set_texture(scene.texture, scene.gray_pyramid)
    f = cam.render(*_pose(scene, 20.0))
    assert f.shape == (128, 128) and f.dtype == np.uint8
    ground = f[cam.ground_start:].astype(np.float32)
    assert ground.std() > 8  # road, lines and grass, not a flat fill
    assert ground.max() > 180 and ground.min() < 90  # white lines and dark asphalt both seen
    rgb = Camera(CameraSpec.preset(kind), 160, 120, 3)
    rgb.set_texture(scene.texture, scene.rgb_pyramid)
    assert rgb.render(*_pose(scene, 20.0)).shape == (120, 160, 3)


def test_sky_above_horizon_and_car_fixed_in_chase_view(scene):
    cam = Camera(CameraSpec.preset("chase"), 128, 128, 1)
    cam.set_texture(scene.texture, scene.gray_pyramid)
    a = cam.render(*_pose(scene, 10.0))
    b = cam.render(*_pose(scene, 200.0))
    g = cam.ground_start
    assert 0 < g < 64
    np.testing.assert_array_equal(a[:g], b[:g])
    r0, r1, c0, c1 = cam.sprite_box
    m = cam.sprite_mask
    np.testing.assert_array_equal(a[r0:r1, c0:c1][m], b[r0:r1, c0:c1][m])


def test_motion_changes_pixels_more_at_higher_speed(scene):
    cam = Camera(CameraSpec.preset("chase"), 128, 128, 1)
    cam.set_texture(scene.texture, scene.gray_pyramid)
    x, y, h = _pose(scene, 30.0)
    base = cam.render(x, y, h).astype(np.int16)
    diffs = []
    for shift in (0.0, 0.5, 1.5, 4.0):
        f = cam.render(x + shift * np.cos(h), y + shift * np.sin(h), h).astype(np.int16)
        diffs.append(np.abs(f - base)[cam.ground_start:].mean())
    assert diffs[0] == 0
    assert diffs[1] < diffs[2] < diffs[3]


def test_distant_rows_do_not_alias(scene):
    """A tiny move must not make far rows flicker: mipmapping averages them."""
    cam = Camera(CameraSpec.preset("driver"), 128, 128, 1)
    cam.set_texture(scene.texture, scene.gray_pyramid)
    flat = Camera(CameraSpec.preset("driver"), 128, 128, 1)
    flat.set_texture(scene.texture, [scene.gray_pyramid[0]])  # level 0 only: aliases
    x, y, h = _pose(scene, 30.0)
    far = slice(cam.ground_start, cam.ground_start + 6)

    def flicker(c):
        a = c.render(x, y, h).astype(np.int16)
        b = c.render(x + 0.3 * np.cos(h), y + 0.3 * np.sin(h), h).astype(np.int16)
        return np.abs(a - b)[far].mean()

    assert flicker(cam) < 0.5 * flicker(flat)


def test_bad_camera_arguments():
    with pytest.raises(ValueError, match="camera must be one of"):
        CameraSpec.preset("fisheye")
    with pytest.raises(ValueError, match="positive"):
        Camera(CameraSpec(), 0, 128, 1)


def test_scene_cache_keeps_scenes_up_to_its_memory_budget(monkeypatch):
    from pixeldrive.sim import scene as scenes

    monkeypatch.setattr(scenes, "_CACHE", type(scenes._CACHE)())
    first = scenes.get_scene("circle", "easy")
    sizes = [scenes.TrackScene(scenes.get_track(t, "easy")).nbytes for t in ("oval", 3)]
    # room for circle and either other one, not for all three
    monkeypatch.setattr(scenes, "CACHE_MB", (first.nbytes + max(sizes)) / 2**20)
    assert scenes.get_scene("circle", "easy") is first  # a hit paints nothing
    second = scenes.get_scene("oval", "easy")
    assert scenes.get_scene("circle", "easy") is first  # now the most recent
    scenes.get_scene(3, "easy")  # over budget: the least recently used (oval) goes
    keys = [k[0] for k in scenes._CACHE]
    assert keys == ["circle", "3"] and scenes.get_scene("oval", "easy") is not second
    assert sum(s.nbytes for s in scenes._CACHE.values()) <= scenes.CACHE_MB * 2**20
    monkeypatch.setattr(scenes, "CACHE_MB", 0.0)
    only = scenes.get_scene(4, "easy")  # the newest scene always stays
    assert list(scenes._CACHE.values()) == [only]


def test_a_scene_keeps_gray_only_and_repaints_its_colour_identically():
    from pixeldrive.sim.scene import TrackScene
    from pixeldrive.sim.texture import build_pyramid, build_texture
    from pixeldrive.sim.track import get_track

    track = get_track("oval", "easy")
    scene = TrackScene(track)
    painted = build_texture(track, seed=track.seed or 0)
    assert scene.texture.rgb is None
    np.testing.assert_array_equal(scene.texture.gray, painted.gray)
    gray_bytes = scene.nbytes
    # every array once: the gray pyramid's first level is the texture's gray image
    assert gray_bytes == (painted.gray.nbytes + painted.road_mask.nbytes
                          + sum(a.nbytes for a in scene.gray_pyramid[1:]))
    colour = scene.rgb_pyramid
    for ours, fresh in zip(colour, build_pyramid(painted.rgb), strict=True):
        np.testing.assert_array_equal(ours, fresh)
    assert scene.nbytes == gray_bytes + sum(a.nbytes for a in colour)
    windowed = TrackScene(track, colour=True)  # a window's scene: colour from the one painting
    assert windowed.texture.rgb is None and windowed.nbytes == scene.nbytes
    for ours, fresh in zip(windowed.rgb_pyramid, colour, strict=True):
        np.testing.assert_array_equal(ours, fresh)
    cam = Camera(CameraSpec.preset("chase"), 64, 64, 3)
    with pytest.raises(ValueError, match="rgb_pyramid"):
        cam.set_texture(scene.texture)  # no colour image to build mipmaps from
