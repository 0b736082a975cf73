import json

import gymnasium as gym
import h5py
import numpy as np
import pytest
from datahelpers import Capture, make_sim, record_sim

from pixeldrive.data import Dataset, DatasetWriter, record, stack_indices, writer_for_env
from pixeldrive.envs import DiscretizeControls, RaceEnv
from pixeldrive.envs.dataset import DatasetReplayEnv


def test_sim_record_replay_gives_identical_frames_actions_rewards_and_info(sim_dataset):
    path, captured = sim_dataset
    env = DatasetReplayEnv(path)
    assert env.observation_space == make_sim().observation_space
    for k, cap in enumerate(captured):
        obs, info = env.reset(options={"episode": k})
        np.testing.assert_array_equal(obs, cap["obs"][0])
        assert {key: info[key] for key in cap["info"][0]} == cap["info"][0]
        for t in range(len(cap["actions"])):
            obs, reward, terminated, truncated, info = env.step(cap["actions"][t])
            np.testing.assert_array_equal(obs, cap["obs"][t + 1])
            np.testing.assert_array_equal(info["recorded_action"], cap["actions"][t])
            np.testing.assert_array_equal(info["action_delta"], np.zeros(3, np.float32))
            assert reward == cap["rewards"][t]
            assert (terminated, truncated) == (cap["terminated"][t], cap["truncated"][t])
            assert {key: info[key] for key in cap["info"][t + 1]} == cap["info"][t + 1]
        assert terminated or truncated
        with pytest.raises(RuntimeError, match="has ended"):
            env.step(None)


def test_each_frame_is_stored_once_and_stacks_are_rebuilt(sim_dataset):
    path, captured = sim_dataset
    ds = Dataset(path)
    assert len(ds) == 3 and ds.stack == 4
    with h5py.File(ds.paths[0], "r") as f:  # read with h5py alone, as another tool would
        n = int(f.attrs["steps"])
        assert f["observations"].shape == (n + 1, 128, 128)
        assert f["actions"].shape == (n, 3)
        assert f["observations"].compression == "gzip" and f["observations"].fletcher32
        np.testing.assert_array_equal(f["observations"][()],
                                      np.stack([o[-1] for o in captured[0]["obs"]]))
        assert "speed" in f["infos"] and "termination" in json.loads(f["infos"].attrs["changes"])
    steps = list(ds.iter_steps())
    assert len(steps) == sum(len(c["actions"]) for c in captured) == ds.total_steps
    flat = [(c, t) for c in captured for t in range(len(c["actions"]))]
    for step, (cap, t) in zip(steps, flat, strict=True):
        np.testing.assert_array_equal(step.obs, cap["obs"][t])
        np.testing.assert_array_equal(step.next_obs, cap["obs"][t + 1])
        np.testing.assert_array_equal(step.action, cap["actions"][t])
    frames = list(ds.iter_frames())
    assert [len(f) for f in frames] == [len(c["obs"]) for c in captured]


def test_stack_indices_pad_with_the_first_frame():
    np.testing.assert_array_equal(stack_indices(3, 4), [[0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 2]])
    np.testing.assert_array_equal(stack_indices(6, 2)[-1], [4, 5])


def test_discrete_actions_store_the_index_and_the_controls(tmp_path):
    env = DiscretizeControls(RaceEnv(track_seed="oval", max_steps=12), 5, 3, 3)
    rng = np.random.default_rng(3)
    picks = []

    def controller(obs):
        picks.append(int(rng.integers(env.action_space.n)))
        return picks[-1]

    with writer_for_env(tmp_path / "d", env, source="sim") as w:
        record(env, controller, 1, w, seed=0)
    ep = Dataset(tmp_path / "d").episode(0)
    np.testing.assert_array_equal(ep.action_index, picks[: ep.steps])
    np.testing.assert_array_equal(ep.actions, env.table[picks[: ep.steps]])
    assert Dataset(tmp_path / "d").manifest["actions"]["discrete"] == {"n": 45, "levels": [5, 3, 3]}


def test_raw_colour_frames_round_trip(tmp_path):
    captured = record_sim(tmp_path / "r", episodes=1, max_steps=5, raw=True)
    env = Capture(make_sim(5, raw=True))
    frames = []
    obs, _ = env.reset(seed=0)
    frames.append(env.render())
    for a in captured[0]["actions"]:
        env.step(a)
        frames.append(env.render())
    ep = Dataset(tmp_path / "r").episode(0, raw=True)
    assert ep.raw.shape == (6, 360, 480, 3)
    np.testing.assert_array_equal(ep.raw, np.stack(frames))
    replay = DatasetReplayEnv(tmp_path / "r", render_mode="rgb_array")
    replay.reset()
    np.testing.assert_array_equal(replay.render(), frames[0])
    replay.step(None)
    np.testing.assert_array_equal(replay.render(), frames[1])
    replay.close()


def test_record_refuses_observations_that_are_not_rolling_stacks(tmp_path):
    class Shuffled(gym.ObservationWrapper):
        def observation(self, obs):
            return obs[::-1].copy()

    env = Shuffled(make_sim(10))
    with DatasetWriter(tmp_path / "x", source="sim") as w, \
            pytest.raises(ValueError, match="shifted by one frame"):
        record(env, lambda obs: np.array([0, 1, 0], np.float32), 1, w, seed=0)
    assert len(Dataset(tmp_path / "x")) == 0


def test_writer_rejects_bad_actions_and_frames(tmp_path):
    with DatasetWriter(tmp_path / "w", source="test") as w:
        w.begin_episode(np.zeros((128, 128), np.uint8))
        with pytest.raises(ValueError, match="finite"):
            w.add_step([0, np.nan, 0], 0.0, False, False, np.zeros((128, 128), np.uint8))
        with pytest.raises(ValueError, match="128×128"):
            w.add_step([0, 1, 0], 0.0, False, False, np.zeros((64, 64), np.uint8))
        w.add_step([0, 1, 0], 1.5, False, False, np.ones((128, 128), np.uint8))
        s = w.end_episode()
    ep = Dataset(tmp_path / "w").episode(0)
    assert s.steps == 1 and s.total_reward == 1.5
    assert ep.truncations.tolist() == [True]  # stopped without a flag: marked truncated


def test_an_episode_read_without_frames_has_the_same_info(sim_dataset):
    path, captured = sim_dataset
    ds = Dataset(path)
    full, bare = ds.episode(0), ds.episode(0, frames=False)
    assert len(bare.frames) == 0 and full.info_changes  # the sim stores non-numeric fields too
    for k in (0, full.steps // 2, full.steps):
        assert bare.info(k) == full.info(k)
