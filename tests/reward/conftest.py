"""Fixtures shared by the reward estimator tests (frame helpers: `reward_frames`)."""

from __future__ import annotations

import pytest

from pixeldrive.sim import Camera, CameraSpec, get_scene


@pytest.fixture(scope="session")
def oval():
    return get_scene("oval")


@pytest.fixture(scope="session")
def chase_cam(oval):
    cam = Camera(CameraSpec.preset("chase"), 128, 128, 1)
    cam.set_texture(oval.texture, oval.gray_pyramid)
    return cam
