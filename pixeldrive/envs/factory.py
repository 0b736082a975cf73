"""Build the env a training config describes: the sim, or any gymnasium env: images go through
`PixelPreprocess`, vectors (LunarLander, BipedalWalker) reach the agent as they are."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..config_sections import EnvConfig
from ..sim.seeds import parse_seed_list
from .preprocess import PixelPreprocess
from .race import RaceEnv
from .wrappers import DiscretizeBox, DiscretizeControls


def make_env(cfg: EnvConfig, discrete: bool, max_steps: int, evaluation: bool = False,
             track_seeds: list[int] | None = None, render_mode: str | None = None) -> gym.Env:
    """The training (or, with `evaluation`, the held-out evaluation) env of a config."""
    if cfg.source == "sim":
        seeds = track_seeds if track_seeds is not None else parse_seed_list(
            cfg.eval_track_seeds if evaluation else cfg.track_seeds)
        # evaluation always scores with the sim's true reward
        estimated = cfg.reward == "estimated" and not evaluation
        if estimated and cfg.obs_type == "state" and render_mode is None:
            render_mode = "rgb_array"  # the estimator needs pictures the state lacks
        env: gym.Env = RaceEnv(
            track_seed=seeds, difficulty=cfg.difficulty, obs_type=cfg.obs_type, size=cfg.size,
            stack=cfg.stack, camera=cfg.camera, action_repeat=cfg.action_repeat,
            max_steps=max_steps, reward="torcs" if cfg.reward == "estimated" else cfg.reward,
            start="grid" if evaluation else cfg.start,
            start_speed=0.0 if evaluation else cfg.start_speed,
            grid_share=0.0 if evaluation else cfg.grid_share, offroad_grace=cfg.offroad_grace,
            stuck_steps=cfg.stuck_steps, render_mode=render_mode,
            **({} if evaluation else {"offroad_penalty": cfg.offroad_penalty,
                                      "stuck_penalty": cfg.stuck_penalty}))
        if estimated:
            from ..reward import EstimatedReward, RewardEstimator

            estimator = RewardEstimator(camera=cfg.camera, stuck_frames=cfg.stuck_steps,
                                        offroad_frames=cfg.offroad_grace + 1)
            env = EstimatedReward(env, estimator, source="render" if cfg.obs_type == "state"
                                  else "observation")
    else:
        env_id = cfg.source.split(":", 1)[1]
        try:
            inner = gym.make(env_id, render_mode=render_mode, max_episode_steps=max_steps)
        except gym.error.Error as exc:
            raise ValueError(f"env.source {cfg.source!r}: gymnasium cannot make {env_id!r}: "
                             f"{exc}") from None
        env = inner if is_vector_space(inner.observation_space) else PixelPreprocess(
            inner, cfg.size, cfg.stack)
    space = env.action_space
    if discrete:
        if isinstance(space, spaces.Discrete):
            return env
        if is_controls_space(space):
            d = cfg.discrete
            return DiscretizeControls(env, d.steer, d.accel, d.brake)
        if is_bounded_box(space):
            return DiscretizeBox(env, cfg.discrete.bins)
        raise ValueError(f"env.source {cfg.source!r}: a discrete agent needs a Discrete or a "
                         f"bounded 1-D Box action space, got {space}")
    if not is_bounded_box(space):
        raise ValueError(f"env.source {cfg.source!r}: ddpg/td3/fork need a bounded 1-D Box "
                         f"action space, got {space} (a DQN-family algorithm takes Discrete)")
    return env


def is_vector_space(space: gym.Space) -> bool:
    """A flat float Box: a state vector for the MLP trunk, not an image."""
    return isinstance(space, spaces.Box) and len(space.shape) == 1 and space.dtype != np.uint8


def is_bounded_box(space: gym.Space) -> bool:
    return (isinstance(space, spaces.Box) and len(space.shape) == 1
            and bool(np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))))


def is_controls_space(space: gym.Space) -> bool:
    """The car's (steer, accel, brake) box, as the sim and CarRacing have it."""
    from pixeldrive.actuation import ACTION_HIGH, ACTION_LOW

    return (isinstance(space, spaces.Box) and space.shape == (3,)
            and np.allclose(space.low, ACTION_LOW) and np.allclose(space.high, ACTION_HIGH))


def action_bounds(space: gym.Space) -> tuple[list[float], list[float]] | None:
    """The box a continuous agent acts in, or None for the car's controls (its own head)."""
    if is_controls_space(space):
        return None
    return [float(v) for v in space.low], [float(v) for v in space.high]
