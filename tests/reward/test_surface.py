"""The TORCS off-tarmac detector on frames labelled by eye, and its place in the profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pixeldrive.games import GameProfile, load_profile
from pixeldrive.reward.scoring import prf
from pixeldrive.reward.sources import ConstantRewardSource, make_reward_source
from pixeldrive.reward.surface import (
    SurfaceDetector,
    features_of,
    fit_surface,
    load_labelled,
)

DATA = Path(__file__).resolve().parents[1] / "data" / "torcs_offroad"
TUNE = ("g-track-1", "e-track-2", "e-track-3")  # what scripts/fit_surface.py fits on
HELD_OUT = "g-track-3"


@pytest.fixture(scope="module")
def labelled() -> tuple[np.ndarray, list[dict], np.ndarray]:
    frames, rows = load_labelled(DATA)
    surface = load_profile("torcs-chase").reward.surface
    feats = features_of(frames, surface["patches"], surface["work_width"])
    return frames, rows, feats


def _detector() -> SurfaceDetector:
    return SurfaceDetector(**load_profile("torcs-chase").reward.surface)


def test_the_labelled_set_is_large_enough_and_split_by_track(labelled) -> None:
    _, rows, _ = labelled
    tracks = {r["track"] for r in rows}
    assert len(rows) >= 300
    assert HELD_OUT in tracks and set(TUNE) <= tracks
    held = [r for r in rows if r["track"] == HELD_OUT]
    assert 0 < sum(r["off_road"] for r in held) < len(held)  # both kinds held out


def test_held_out_track_f1_meets_the_target(labelled) -> None:
    frames, rows, _ = labelled
    det = _detector()
    held = [i for i, r in enumerate(rows) if r["track"] == HELD_OUT]
    pred = np.array([det.off_road(frames[i]) for i in held])
    truth = np.array([rows[i]["off_road"] for i in held])
    assert prf(pred, truth)["f1"] >= 0.9


def test_the_shipped_model_was_fitted_on_the_tune_tracks_only(labelled) -> None:
    _, rows, feats = labelled
    pick = [i for i, r in enumerate(rows) if r["track"] in TUNE]
    refit = fit_surface(feats[pick], [rows[i]["off_road"] for i in pick])
    shipped = _detector().model
    np.testing.assert_allclose(refit.weights, shipped.weights, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(refit.mean, shipped.mean, rtol=1e-9)


def test_plain_tarmac_is_on_and_grass_is_off() -> None:
    det = _detector()
    tarmac = np.full((480, 640, 3), 100, np.uint8)  # flat mid gray: asphalt
    grass = np.zeros((480, 640, 3), np.uint8)
    grass[...] = (70, 140, 50)  # saturated green
    assert not det.off_road(tarmac)
    assert det.off_road(grass)


def test_a_gray_frame_is_refused_with_the_form_it_needs() -> None:
    with pytest.raises(ValueError, match="RGB uint8"):
        _detector().off_road(np.zeros((48, 64), np.uint8))


def test_bad_surface_settings_fail_when_the_profile_loads() -> None:
    data = load_profile("torcs-chase").model_dump()
    data["reward"]["surface"]["patches"] = [[0.5, 0.5, 0.2, 0.9]]
    with pytest.raises(ValueError, match="patch"):
        GameProfile.model_validate(data)
    data["reward"]["surface"] = {"patches": [[0, 0, 1, 1]], "model": "torcs/nothing.npz"}
    with pytest.raises(ValueError, match="fit_surface"):
        GameProfile.model_validate(data)


def test_a_model_for_other_patches_is_refused() -> None:
    surface = dict(load_profile("torcs-chase").reward.surface)
    surface["patches"] = surface["patches"][:2]
    with pytest.raises(ValueError, match="refit"):
        SurfaceDetector(**surface)


def test_the_profiles_reward_source_reports_off_road(labelled) -> None:
    frames, rows, _ = labelled
    source = make_reward_source(load_profile("torcs-chase").reward)
    assert isinstance(source, ConstantRewardSource)
    source.reset()
    on = next(i for i, r in enumerate(rows) if r["track"] == HELD_OUT and not r["off_road"])
    off = next(i for i, r in enumerate(rows) if r["track"] == HELD_OUT and r["off_road"]
               and _detector().off_road(frames[i]))
    assert source(frames[on]).info["off_road"] is False
    assert source(frames[off]).info["off_road"] is True
