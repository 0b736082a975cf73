"""The sim's scripted drivers: the expert (reads the sim's state), random and zero controls."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from .episodes import Controller
from .sim import Expert

CONTROLLERS = ("expert", "random", "zero")


def sim_controller(name: str, env: gym.Env, seed: int | None = None) -> Controller:
    """A scripted driver of the sim (`CONTROLLERS`) as a function of the observation giving
    the next action; `env` is Race-v0, wrapped or not. The expert reads the sim's state, the
    others ignore it."""
    env = env.unwrapped
    if name == "expert":
        cache: dict = {}

        def expert_action(obs: np.ndarray) -> np.ndarray:
            track = env.sim.track
            if cache.get("track") is not track:
                cache["track"], cache["expert"] = track, Expert(track, env.sim.params)
            return np.array(cache["expert"].act(env.sim), np.float32)
        return expert_action
    if name == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: rng.uniform(env.action_space.low, env.action_space.high).astype(
            np.float32)
    if name == "zero":
        return lambda obs: np.zeros(3, np.float32)
    raise ValueError(f"unknown controller {name!r}; choose one of {CONTROLLERS}")
