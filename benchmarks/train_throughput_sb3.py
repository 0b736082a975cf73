"""The stable-baselines3 side of benchmarks/train_throughput.py: `DQN("CnnPolicy")` on our
MnihEncoder, timed the same way."""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import torch
from pixeldrive.models import MnihEncoder, build_q_network
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from train_throughput_common import BATCH, TRAIN_EVERY, Timed, config, ms

from pixeldrive.envs.factory import make_env
from pixeldrive.envs.wrappers import Discretize1053


class MnihExtractor(BaseFeaturesExtractor):
    """pixeldrive's MnihEncoder as an SB3 features extractor: the same layers, the same work."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 512) -> None:
        super().__init__(observation_space, features_dim)
        c, h, _ = observation_space.shape
        self.encoder = MnihEncoder(c, h, width=1.0, features=features_dim)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.encoder(observations)


class StepClock(BaseCallback):
    def __init__(self, start: int, end: int) -> None:
        super().__init__()
        self.start, self.end, self.marks = start, end, {}
        self.timed: Timed | None = None

    def _on_step(self) -> bool:
        n = self.num_timesteps
        if n in (self.start, self.end):
            self.marks[n] = time.perf_counter()
            if self.timed:
                self.timed.on = n == self.start
        return True


def run_sb3(args: argparse.Namespace, steps: int,
            keep: dict[str, Any] | None = None) -> dict[str, Any]:
    total = args.learning_starts + steps
    cfg = config(args, total)
    env = Discretize1053(make_env(cfg.env, discrete=False, max_steps=cfg.num_max_steps))
    model = DQN(
        "CnnPolicy", env, learning_rate=1e-4, buffer_size=args.buffer,
        learning_starts=args.learning_starts, batch_size=BATCH, gamma=0.99,
        train_freq=(TRAIN_EVERY, "step"), gradient_steps=1,
        target_update_interval=1000 * TRAIN_EVERY, exploration_initial_eps=1.0,
        exploration_final_eps=0.05, exploration_fraction=args.explore_steps / total,
        max_grad_norm=10.0, optimize_memory_usage=False, seed=0, device="cpu", verbose=0,
        policy_kwargs={"features_extractor_class": MnihExtractor,
                       "features_extractor_kwargs": {"features_dim": 512},
                       "net_arch": [], "normalize_images": False})
    train = Timed(model.train)
    model.train = train
    clock = StepClock(args.learning_starts, total)
    clock.timed = train
    model.learn(total_timesteps=total, callback=clock)
    if keep is not None:
        keep["sb3"] = lambda: model.train(gradient_steps=1, batch_size=BATCH)
    wall = clock.marks[total] - clock.marks[args.learning_starts]
    ours_params = sum(p.numel() for p in build_q_network((4, 128, 128), 1053).parameters())
    sb3_params = sum(p.numel() for p in model.q_net.parameters())
    assert sb3_params == ours_params, (sb3_params, ours_params)
    return {"env_steps": steps, "seconds": wall, "steps_per_s": steps / wall,
            "updates": len(train.times), "train_call": ms(train.times),
            "q_net_parameters": sb3_params}
