"""ViewShift: frames re-drawn as if the car stood off its line, the steer corrected back."""

import numpy as np
import pytest

from pixeldrive.agents.augment import ViewShift
from pixeldrive.agents.replay import ReplayMemory


class Fixed:
    """An rng whose uniform draws are given: first the offsets, then the yaws."""

    def __init__(self, offsets, yaws):
        self.draws = [np.asarray(offsets, float), np.asarray(yaws, float)]

    def uniform(self, low, high, n):
        return self.draws.pop(0)


def column_frames(b=1, s2=2, h=8, w=16, col=4):
    f = np.zeros((b, s2, h, w), np.uint8)
    f[..., col] = 200
    return f


def test_row_shifts_grow_linearly_below_the_horizon_and_yaw_moves_every_row():
    vs = ViewShift(0.5, 0.0, 0.0, 0.0, 0.0)
    # height 8, horizon row 4: rows 5, 6, 7 are 1/4, 2/4, 3/4 of the way to the bottom
    s = vs.row_shifts(np.array([8.0]), np.array([1.0]), 8)
    np.testing.assert_allclose(s[0], [1, 1, 1, 1, 1, 3, 5, 7])


def test_a_column_moves_right_by_each_rows_shift_and_the_steer_is_corrected():
    vs = ViewShift(0.5, 0.5, 0.5, steer_per_offset=0.5, steer_per_yaw=2.0)
    frames = column_frames()
    actions = np.array([[0.1, 0.7, 0.0]], np.float32)
    # offset 0.5 of 16 px = 8 px at the bottom, yaw 1/16 of the width = 1 px
    out, acts = vs(frames, actions, Fixed([0.5], [1 / 16]))
    for row, shift in enumerate([1, 1, 1, 1, 1, 3, 5, 7]):
        for k in range(2):
            assert np.flatnonzero(out[0, k, row]).tolist() == [4 + shift], (row, k)
    # 0.1 + 0.5 * 0.5 + 2.0 / 16
    np.testing.assert_allclose(acts[0], [0.1 + 0.25 + 0.125, 0.7, 0.0], rtol=1e-6)
    assert actions[0, 0] == pytest.approx(0.1), "the sampled actions are not changed in place"


def test_a_leftward_shift_steers_left_and_the_steer_stays_within_lock():
    vs = ViewShift(0.0, 0.5, 0.0, steer_per_offset=4.0, steer_per_yaw=0.0)
    out, acts = vs(column_frames(col=10), np.array([[-0.2, 0, 0]], np.float32),
                   Fixed([-0.25], [0.0]))
    # horizon at the top: the bottom row (7 of 8) moves 7/8 of 4 px = 3.5 px left, which
    # splits the column between columns 6 and 7
    assert out[0, 0, 7, 6] == out[0, 0, 7, 7] == 100
    assert acts[0, 0] == -1.0


def test_still_pixels_keep_their_place_and_pull_no_scene_pixels_across():
    rng = np.random.default_rng(0)
    scene = rng.integers(0, 40, (6, 8, 16)).astype(np.uint8)
    scene[:, 0:2, 10:12] = 50                        # an overlay, the same in every frame
    static = ViewShift.static_pixels(scene, min_blob=100)
    assert static[0:2, 10:12].all() and static.sum() == 4
    frames = column_frames(col=4)
    frames[..., 0:2, 10:12] = 50
    vs = ViewShift(0.0, 0.0, 0.5, 0.0, 0.0, static)
    out, _ = vs(frames, np.zeros((1, 3), np.float32), Fixed([0.0], [2 / 16]))  # 2 px right
    assert (out[..., 0:2, 10:12] == 50).all(), "the overlay stays"
    # columns 12 and 13 would be drawn from the overlay's columns: they keep their own pixels
    assert (out[..., 0:2, 12:14] == 0).all()
    assert (out[..., 2:, 12] == 0).all() and (out[..., :, 6] == 200).all()
    assert (out[..., :, 4] == 0).all()


def test_a_gauge_with_a_moving_needle_is_kept_whole():
    frames = np.full((4, 12, 12), 90, np.uint8)
    frames[:, 2:9, 2:9] = 255                       # the gauge's face
    for t in range(4):
        frames[t, 5, 3 + t] = 0                     # its needle, somewhere else each frame
    frames[:, :, 10:] = np.arange(4)[:, None, None] * 40   # the scene changes
    static = ViewShift.static_pixels(frames)
    assert static[2:9, 2:9].all(), "the needle's pixels are inside the face's hull"
    assert not static[:, 10:].any()


def test_replay_memory_applies_the_view_shift_to_sampled_batches_only():
    vs = ViewShift(0.5, 0.3, 0.0, steer_per_offset=1.0, steer_per_yaw=0.0)
    m = ReplayMemory(16, (2, 8, 16), action_shape=(3,), action_dtype=np.float32, seed=0,
                     view_shift=vs)
    frame = column_frames(1, 2)[0]
    for _ in range(8):
        m.add(frame, np.array([0.0, 1.0, 0.0], np.float32), 0.0, frame, False, False)
    batch = m.sample(32)
    steer = batch.actions[:, 0]
    assert np.abs(steer).max() > 0.1 and len(np.unique(steer)) > 8
    # the bottom row's column moved by steer / steer_per_offset of the width, times 7/8
    for obs, s in zip(batch.obs, steer, strict=True):
        ink = obs[-1, 7].astype(float)
        centre = (ink * np.arange(16)).sum() / ink.sum()
        assert centre == pytest.approx(4 + s * 16 * 3 / 4, abs=0.05)
    # stored frames are untouched
    assert np.array_equal(m._frames[m._frame[0]], frame[-1])


def test_view_shift_needs_a_continuous_steer():
    with pytest.raises(ValueError, match="view shifts"):
        ReplayMemory(8, (2, 8, 16), seed=0, view_shift=ViewShift(0.5, 0.1, 0.0, 1.0, 0.0))
