"""Build the env a training config describes: the sim, or any gymnasium env with images."""

from __future__ import annotations

import gymnasium as gym
from gymnasium import spaces

from ..config import EnvConfig
from ..sim.seeds import parse_seed_list
from .preprocess import PixelPreprocess
from .race import RaceEnv
from .wrappers import DiscretizeControls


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
        env = PixelPreprocess(inner, cfg.size, cfg.stack)
    if discrete:
        space = env.action_space
        if isinstance(space, spaces.Discrete):
            return env
        if not (isinstance(space, spaces.Box) and space.shape == (3,)):
            raise ValueError(f"env.source {cfg.source!r}: a discrete agent needs a Discrete or "
                             f"a (steer, accel, brake) Box action space, got {space}")
        d = cfg.discrete
        return DiscretizeControls(env, d.steer, d.accel, d.brake)
    if not (isinstance(env.action_space, spaces.Box) and env.action_space.shape == (3,)):
        raise ValueError(f"env.source {cfg.source!r}: DDPG/TD3 need a (steer, accel, brake) Box "
                         f"action space, got {env.action_space}")
    return env
