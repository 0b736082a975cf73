"""Agents: DQN (plain, Double, Dueling Double), DDPG, TD3 and TD3-FORK, with shared replay and exploration.

The agent classes load on first use, so `agents.registry` (what `config.py` validates against)
imports without torch."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .registry import ALGORITHMS, AlgorithmSpec, algorithm

if TYPE_CHECKING:
    import numpy as np
    import torch

    from ..config import TrainConfig
    from .base import Agent
    from .ddpg import DDPGAgent
    from .dqn import DQNAgent
    from .td3 import TD3Agent

__all__ = ["ALGORITHMS", "Agent", "AlgorithmSpec", "DDPGAgent", "DQNAgent", "TD3Agent",
           "algorithm", "make_agent"]

_LAZY = {"Agent": "base", "DDPGAgent": "ddpg", "DQNAgent": "dqn", "TD3Agent": "td3"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def make_agent(
    cfg: TrainConfig,
    obs_shape: tuple[int, ...],
    n_actions: int | None = None,
    device: str | torch.device = "cpu",
    rng: np.random.Generator | None = None,
    action_bounds: tuple[list[float], list[float]] | None = None,
) -> Agent:
    """The agent a config asks for; `n_actions` is required by the discrete (DQN) family;
    `action_bounds` (low, high) gives a continuous agent a box of actions other than the car's
    controls (a gym: env's)."""
    spec = algorithm(cfg.algorithm)
    if spec.discrete:
        if n_actions is None:
            raise ValueError(f"{cfg.algorithm} needs a discrete action count")
        return spec.agent_class()(cfg, obs_shape, n_actions, device, rng)
    return spec.agent_class()(cfg, obs_shape, device, rng, action_bounds=action_bounds)
