"""Agents: DQN (plain, Double, Dueling Double), DDPG and TD3, with shared replay and exploration."""

from __future__ import annotations

import numpy as np
import torch

from ..config import TrainConfig
from .base import Agent
from .ddpg import DDPGAgent
from .dqn import DQNAgent
from .td3 import TD3Agent

__all__ = ["Agent", "DDPGAgent", "DQNAgent", "TD3Agent", "make_agent"]


def make_agent(
    cfg: TrainConfig,
    obs_shape: tuple[int, ...],
    n_actions: int | None = None,
    device: str | torch.device = "cpu",
    rng: np.random.Generator | None = None,
) -> Agent:
    """The agent a config asks for; `n_actions` is required by the DQN family."""
    if cfg.discrete:
        if n_actions is None:
            raise ValueError(f"{cfg.algorithm} needs a discrete action count")
        return DQNAgent(cfg, obs_shape, n_actions, device, rng)
    cls = TD3Agent if cfg.algorithm == "td3" else DDPGAgent
    return cls(cfg, obs_shape, device, rng)
