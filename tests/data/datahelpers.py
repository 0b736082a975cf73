"""Helpers of the dataset tests: record short sim episodes, keeping what the env returned."""

import gymnasium as gym
import numpy as np

import pixeldrive  # noqa: F401  (registers Race-v0)
from pixeldrive.controllers import sim_controller
from pixeldrive.data import record, writer_for_env


class Capture(gym.Wrapper):
    """Keeps every observation, action, reward, flag and info the env produced."""

    def __init__(self, env):
        super().__init__(env)
        self.episodes = []

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.episodes.append({"obs": [obs], "info": [info], "actions": [], "rewards": [],
                              "terminated": [], "truncated": []})
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        ep = self.episodes[-1]
        ep["obs"].append(obs)
        ep["info"].append(info)
        ep["actions"].append(np.asarray(action, np.float32).copy())
        ep["rewards"].append(reward)
        ep["terminated"].append(terminated)
        ep["truncated"].append(truncated)
        return obs, reward, terminated, truncated, info


def make_sim(max_steps=40, raw=False, track_seed="oval"):
    return gym.make("pixeldrive/Race-v0", track_seed=track_seed, max_steps=max_steps,
                    render_mode="rgb_array" if raw else None)


def record_sim(path, episodes=2, max_steps=40, controller="random", seed=0, raw=False,
               force=False):
    """Records sim episodes into `path`; returns what the env gave, episode by episode."""
    env = Capture(make_sim(max_steps, raw))
    with writer_for_env(path, env, source="sim", force=force) as writer:
        record(env, sim_controller(controller, env, seed), episodes, writer, seed=seed, raw=raw)
    return env.episodes
