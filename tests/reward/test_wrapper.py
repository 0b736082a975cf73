import gymnasium as gym
import numpy as np
import pytest

import pixeldrive  # noqa: F401  (registers pixeldrive/Race-v0)
from pixeldrive.reward import Estimate, EstimatedReward, RewardEstimator
from pixeldrive.reward.calibrate import Truth, drive, jitter, seed_range
from pixeldrive.reward.wrapper import newest_frame
from pixeldrive.sim import CameraSpec


def make(**kw):
    return gym.make("pixeldrive/Race-v0", track_seed="oval", start="grid", **kw)


def test_wrapper_swaps_the_reward_and_keeps_the_true_one():
    env, twin = EstimatedReward(make()), make()
    obs, info = env.reset(seed=3)
    twin.reset(seed=3)
    assert isinstance(info["estimated"], Estimate)
    rewards = []
    for _ in range(25):
        a = np.array([0.0, 0.7, 0.0], np.float32)
        obs, r, term, trunc, info = env.step(a)
        _, r_true, *_ = twin.step(a)
        assert info["true_reward"] == pytest.approx(r_true)
        assert r == info["estimated"].reward
        rewards.append((r, r_true))
    est, true = np.array(rewards).T
    assert np.corrcoef(est, true)[0, 1] > 0.95
    assert est[-1] == pytest.approx(true[-1], rel=0.1)
    env.close()
    twin.close()


def test_wrapper_ends_the_episode_off_the_road():
    env = EstimatedReward(make(offroad_grace=10_000), RewardEstimator(offroad_frames=2))
    env.reset(seed=0)
    steps, term = 0, False
    while not term and steps < 200:
        _, r, term, _, info = env.step(np.array([-1.0, 0.6, 0.0], np.float32))  # full lock
        steps += 1
    assert term and info["termination"] is None  # the env itself would have gone on
    assert info["estimated"].off_road and r == -20.0 and info["off_track"]
    # the same drive with terminate=False only reports it
    env = EstimatedReward(make(offroad_grace=10_000), RewardEstimator(offroad_frames=2),
                          terminate=False)
    env.reset(seed=0)
    for _ in range(steps):
        _, _, term, _, info = env.step(np.array([-1.0, 0.6, 0.0], np.float32))
        assert not term
    assert info["estimated"].off_road


def test_wrapper_reads_the_rendered_view():
    env = EstimatedReward(make(render_mode="rgb_array"), source="render")
    ref = EstimatedReward(make())
    env.reset(seed=1)
    ref.reset(seed=1)
    for _ in range(15):
        a = np.array([0.1, 0.6, 0.0], np.float32)
        _, _, _, _, info = env.step(a)
        _, _, _, _, info_ref = ref.step(a)
    a, b = info["estimated"], info_ref["estimated"]
    assert a.track_pos == pytest.approx(info["track_pos"], abs=0.05)
    assert a.track_pos == pytest.approx(b.track_pos, abs=0.05)
    assert a.speed == pytest.approx(info["speed"], rel=0.1)


def test_render_source_needs_a_render_mode():
    with pytest.raises(ValueError, match="render_mode"):
        EstimatedReward(make(), source="render").reset(seed=0)
    with pytest.raises(ValueError, match="source"):
        EstimatedReward(make(), source="screen")


def test_newest_frame_of_stacks_and_single_frames():
    stack = np.arange(4 * 8 * 8, dtype=np.uint8).reshape(4, 8, 8)
    assert newest_frame(stack) is not None and np.array_equal(newest_frame(stack), stack[-1])
    rgb = np.zeros((8, 8, 3), np.uint8)
    assert newest_frame(rgb).shape == (8, 8, 3)
    rgb_stack = np.zeros((3, 8, 8, 3), np.uint8)
    assert newest_frame(rgb_stack).shape == (8, 8, 3)
    assert newest_frame(np.zeros((8, 8), np.uint8)).shape == (8, 8)


def test_drive_yields_frames_with_consistent_truth():
    rng = np.random.default_rng(0)
    cams = {"a": CameraSpec.preset("chase"), "b": CameraSpec(height=3.0)}
    out = list(drive([0], cams, 12, rng))
    assert len(out) == 12 and out[0][2] and not any(new for _, _, new in out[1:])
    frames, truth, _ = out[-1]
    assert set(frames) == {"a", "b"} and frames["a"].shape == (128, 128)
    assert isinstance(truth, Truth) and truth.speed > 0 and truth.episode == 0
    assert not np.array_equal(frames["a"], frames["b"])


def test_seed_ranges_and_jitter():
    assert seed_range("5000-5003") == [5000, 5001, 5002, 5003]
    assert seed_range("1,4,7") == [1, 4, 7]
    f = np.full((16, 16), 100, np.uint8)
    g = jitter(f, np.random.default_rng(1))
    assert g.dtype == np.uint8 and g.shape == f.shape and not np.array_equal(f, g)
