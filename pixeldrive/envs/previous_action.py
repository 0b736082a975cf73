"""`PreviousAction`: the action still in flight, added to a real-time env's observation."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pixeldrive.actuation import ACTION_HIGH, ACTION_LOW


class PreviousAction(gym.ObservationWrapper):
    """Adds the action in flight to the observation: `{"frames": ..., "action": (3,)}`.

    In real time the previous action is still applied while the policy decides the next one;
    a policy that sees it can account for it (rtgym's action buffer of length 1).
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.observation_space = spaces.Dict({
            "frames": env.observation_space,
            "action": spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)})
        self._action = np.zeros(3, np.float32)

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._action = np.zeros(3, np.float32)
        return super().reset(**kwargs)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._action = np.asarray(info.get("action_in_flight", action), np.float32)
        return self.observation(obs), reward, terminated, truncated, info

    def observation(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        return {"frames": observation, "action": self._action.copy()}
