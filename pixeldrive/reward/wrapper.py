"""`EstimatedReward`: any pixel env's reward replaced by the estimate from its frames.

The env's own reward is kept in `info["true_reward"]` (where the env has one worth scoring
against, such as the sim), and the whole `Estimate` goes into `info["estimated"]`. For
`pixeldrive/Screen-v0`, which has no reward of its own, the same estimator is a reward source
instead: `EstimatorRewardSource` (`sources.py`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from .estimator import Estimate, RewardEstimator

FRAME_SOURCES = ("observation", "render")


def newest_frame(obs: Any) -> np.ndarray:
    """The latest frame of an observation: the frame itself (HxW, HxWx3) or the last of a
    stack, oldest first ((N, H, W) as the sim stacks gray frames, or (N, H, W, 3))."""
    a = np.asarray(obs)
    if a.ndim == 4:
        return a[-1]
    if a.ndim == 3 and a.shape[-1] not in (1, 3, 4):
        return a[-1]
    return a


class EstimatedReward(gym.Wrapper):
    """Reward (and optionally episode ends) from `RewardEstimator` instead of the env.

    Args:
        env: any env whose observation is a frame or a stack of frames, or that renders.
        estimator: the estimator to use (default: `RewardEstimator()` for the sim's chase
            camera).
        source: "observation" (the newest frame of each observation) or "render" (the frame
            `env.render()` returns; the env needs `render_mode="rgb_array"`).
        frame_fn: a custom observation → frame function; overrides `source`.
        terminate: end the episode when the estimator's `terminated` is set (off the road,
            stuck, ... as configured in the estimator), on top of the env's own ends.
    """

    def __init__(self, env: gym.Env, estimator: RewardEstimator | None = None,
                 source: str = "observation",
                 frame_fn: Callable[[Any], np.ndarray] | None = None,
                 terminate: bool = True) -> None:
        super().__init__(env)
        if source not in FRAME_SOURCES:
            raise ValueError(f"source must be one of {FRAME_SOURCES}, got {source!r}")
        self.estimator = estimator or RewardEstimator()
        self.source, self.frame_fn, self.terminate = source, frame_fn, terminate
        self.last_estimate: Estimate | None = None

    def _frame(self, obs: Any) -> np.ndarray:
        if self.frame_fn is not None:
            return self.frame_fn(obs)
        if self.source == "render":
            frame = self.env.render()
            if frame is None:
                raise ValueError("EstimatedReward(source='render'): env.render() returned "
                                 "None; make the env with render_mode='rgb_array'")
            return np.asarray(frame)
        return newest_frame(obs)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.estimator.reset()
        self.last_estimate = self.estimator.update(self._frame(obs))
        info = dict(info)
        info["estimated"] = self.last_estimate
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        est = self.estimator.update(self._frame(obs))
        self.last_estimate = est
        info = dict(info)
        info["true_reward"] = float(reward)
        info["estimated"] = est
        if self.terminate and est.terminated:
            terminated = True
        return obs, float(est.reward), terminated, truncated, info
