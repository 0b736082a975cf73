import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env

from pixeldrive.envs.dataset import DatasetReplayEnv


def test_passes_the_gymnasium_env_checker(sim_dataset):
    path, _ = sim_dataset
    check_env(DatasetReplayEnv(path), skip_render_check=True)
    spec = EnvSpec("pixeldrive/DatasetReplay-v0",
                   entry_point="pixeldrive.envs.dataset:DatasetReplayEnv",
                   kwargs={"dataset": str(path), "order": "random"})
    env = gym.make(spec, render_mode="rgb_array")
    assert env.observation_space == gym.make("pixeldrive/Race-v0").observation_space
    check_env(env.unwrapped)


def test_sequential_order_wraps_and_a_seeded_reset_starts_again(sim_dataset):
    path, _ = sim_dataset
    env = DatasetReplayEnv(path, episodes=[2, 0])
    seen = [env.reset()[1]["dataset_episode"] for _ in range(3)]
    assert seen == [2, 0, 2]
    assert env.reset(seed=5)[1]["dataset_episode"] == 2
    assert env.reset(options={"episode": 1})[1]["dataset_episode"] == 1


def test_random_order_follows_the_seed(sim_dataset):
    path, _ = sim_dataset

    def draws(seed):
        env = DatasetReplayEnv(path, order="random")
        first = env.reset(seed=seed)[1]["dataset_episode"]
        return [first] + [env.reset()[1]["dataset_episode"] for _ in range(11)]

    assert draws(1) == draws(1)
    assert set(draws(1)) == {0, 1, 2}


def test_the_given_action_is_compared_not_obeyed(sim_dataset):
    path, captured = sim_dataset
    env = DatasetReplayEnv(path)
    env.reset(options={"episode": 0})
    other = np.array([1.0, 0.0, 1.0], np.float32)
    obs, reward, *_, info = env.step(other)
    np.testing.assert_array_equal(obs, captured[0]["obs"][1])
    assert reward == captured[0]["rewards"][0]
    np.testing.assert_allclose(info["action_delta"], other - captured[0]["actions"][0])
    assert "action_delta" not in env.step(None)[4]


def test_render_without_colour_frames_gives_the_gray_frame(sim_dataset):
    path, captured = sim_dataset
    env = DatasetReplayEnv(path, render_mode="rgb_array")
    env.reset(options={"episode": 1})
    img = env.render()
    assert img.shape == (128, 128, 3)
    np.testing.assert_array_equal(img[:, :, 1], captured[1]["obs"][0][-1])


def test_bad_arguments_are_clear_errors(sim_dataset, tmp_path):
    path, _ = sim_dataset
    with pytest.raises(ValueError, match="out of range"):
        DatasetReplayEnv(path, episodes=[7])
    with pytest.raises(ValueError, match="order"):
        DatasetReplayEnv(path, order="backwards")
    with pytest.raises(RuntimeError, match="before reset"):
        DatasetReplayEnv(path).step(None)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        DatasetReplayEnv(tmp_path / "none")


def test_a_smaller_stack_is_rebuilt_from_the_same_frames(sim_dataset):
    path, captured = sim_dataset
    env = DatasetReplayEnv(path, stack=2)
    obs, _ = env.reset(options={"episode": 0})
    assert obs.shape == (2, 128, 128) and env.observation_space.shape == (2, 128, 128)
    for _ in range(3):
        obs, *_ = env.step(None)
    np.testing.assert_array_equal(obs, captured[0]["obs"][3][2:])
