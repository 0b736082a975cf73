import math

import numpy as np
import pytest

from pixeldrive.sim import generate_track, get_track, named_track
from pixeldrive.sim.track import ROAD_WIDTH_M


def test_same_seed_same_track_and_different_seeds_differ():
    a = generate_track.__wrapped__(5, "normal")
    b = generate_track.__wrapped__(5, "normal")
    c = generate_track.__wrapped__(6, "normal")
    np.testing.assert_array_equal(a.points, b.points)
    assert a.points.shape != c.points.shape or not np.allclose(a.points, c.points)


@pytest.mark.parametrize("seed", range(8))
def test_normal_tracks_demand_driving(seed):
    tr = generate_track(seed, "normal")
    assert 1000 <= tr.length <= 3000
    tight = [r for _, r in tr.corners(max_radius=60) if r <= 25.0]
    assert len(tight) >= 2, f"seed {seed}: only {len(tight)} corners of radius <= 25 m"
    assert tr.min_radius >= 10.0
    # a straight at least 150 m long, where the car can get close to top speed
    straight = np.abs(tr.curvature) < 1 / 400
    run = best = 0
    for flag in np.concatenate([straight, straight]):
        run = run + 1 if flag else 0
        best = max(best, run)
    assert min(best, tr.n) * tr.ds >= 150


@pytest.mark.parametrize("seed", range(6))
def test_tracks_never_come_close_to_themselves(seed):
    tr = generate_track(seed, "normal")
    p = tr.points[::3]
    d = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1))
    idx = np.arange(len(p))
    gap = np.abs(idx[:, None] - idx[None])
    gap = np.minimum(gap, len(p) - gap) * 3 * tr.ds
    assert d[gap > 120].min() > ROAD_WIDTH_M + 2


def test_easy_is_gentle_and_hard_is_tighter():
    easy = [generate_track(s, "easy") for s in range(5)]
    hard = [generate_track(s, "hard") for s in range(5)]
    assert min(t.min_radius for t in easy) >= 45
    assert max(t.min_radius for t in hard) <= 20
    assert max(t.length for t in easy) < min(t.length for t in hard)


def test_circle_projection_geometry():
    tr = named_track("circle")
    assert tr.length == pytest.approx(2 * math.pi * 100, rel=1e-3)
    assert np.abs(tr.curvature).mean() == pytest.approx(0.01, rel=1e-3)
    # the circle starts at angle -90° and runs counter-clockwise: left of travel is inward
    for phi_deg, radius in ((-90, 100.0), (0, 103.0), (45, 97.5), (180, 100.0)):
        phi = math.radians(phi_deg)
        x, y = radius * math.cos(phi), radius * math.sin(phi)
        i, s, lateral = tr.project(x, y)
        assert lateral == pytest.approx(100.0 - radius, abs=0.05)
        expected_s = ((phi + math.pi / 2) % (2 * math.pi)) * 100.0
        assert min(abs(s - expected_s), tr.length - abs(s - expected_s)) < 0.1
        assert math.remainder(tr.heading_at(s) - (phi + math.pi / 2), math.tau) == \
            pytest.approx(0, abs=0.02)


def test_windowed_projection_matches_full_search_along_a_lap():
    tr = generate_track(2, "normal")
    hint = None
    rng = np.random.default_rng(0)
    for s in np.arange(0, tr.length, 3.7):
        x, y = tr.point_at(s)
        i = int(s / tr.ds) % tr.n
        off = rng.uniform(-4, 4)
        x, y = x + tr.normals[i, 0] * off, y + tr.normals[i, 1] * off
        fast = tr.project(x, y, hint)
        full = tr.project(x, y)
        hint = fast[0]
        assert fast[0] == full[0]
        assert fast[2] == pytest.approx(off, abs=0.2)


def test_get_track_accepts_names_and_seeds_and_rejects_unknown():
    assert get_track("oval").name == "oval"
    assert get_track("7").seed == 7
    with pytest.raises(ValueError, match="unknown track name 'moon'"):
        get_track("moon")
    with pytest.raises(ValueError, match="difficulty"):
        generate_track(1, "insane")


def test_a_mirrored_track_turns_the_other_way_with_the_same_corners():
    track, mirror = get_track(1005), get_track("m1005")
    assert mirror is get_track("m1005")  # cached like the original
    assert mirror.length == pytest.approx(track.length)
    assert np.allclose(mirror.curvature, -track.curvature)
    # the generator's loops run counter-clockwise: left corners only, and right ones mirrored
    assert (track.curvature > 1 / 60).any() and not (track.curvature < -1 / 60).any()
    assert (mirror.curvature < -1 / 60).any() and not (mirror.curvature > 1 / 60).any()
    assert [r for _, r in mirror.corners()] == pytest.approx([r for _, r in track.corners()])
    assert mirror.seed == 1005 and mirror.name == "m" + track.name
    assert get_track("moval").curvature.min() < 0 < get_track("oval").curvature.max()
    with pytest.raises(ValueError, match="unknown track name 'moon'"):
        get_track("moon")
    from pixeldrive.sim.track import mirrored_base

    assert [mirrored_base(t) for t in ("m1005", "moval", 1005, "1005", "oval", "moon", "m")] == [
        "1005", "oval", None, None, None, None, None]


def test_track_seed_lists_take_mirrored_seeds_ranges_and_names():
    from pixeldrive.sim.seeds import parse_seed_list

    assert parse_seed_list("3-4,m7-8,m2,moval,oval") == [3, 4, "m7", "m8", "m2", "moval",
                                                        "oval"]
    with pytest.raises(ValueError):
        parse_seed_list("moon")
    with pytest.raises(ValueError, match="backwards"):
        parse_seed_list("m9-8")
