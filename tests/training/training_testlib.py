"""Helpers for the training tests: a tiny pixel task as a gymnasium env, and small configs.

`BarSide-v0` shows a 64x64 RGB frame with one bright vertical bar in its left or right half,
drawn anew every step. Steering towards the bar's side (the sign of steer) earns +1, anything
else -1, so a policy that reads the newest frame scores +1 per step and a blind one 0 on
average. Episodes last `EPISODE_STEPS` steps and end by truncation.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import register, registry

_REPO_ROOT = str(Path(__file__).resolve().parents[2])
if _REPO_ROOT not in sys.path:
    sys.path.insert(0, _REPO_ROOT)

from pixeldrive.config import TrainConfig, validate_config  # noqa: E402

ENV_ID = "pixeldrive-tests/BarSide-v0"
SOURCE = f"gym:{ENV_ID}"
FRAME = 64
EPISODE_STEPS = 20
BAR_WIDTH = 8


def draw_frame(side: int, rng: np.random.Generator) -> np.ndarray:
    """A frame with the bar in the left (`side` -1) or right (+1) half, on a noisy background."""
    frame = rng.integers(0, 40, (FRAME, FRAME, 3), dtype=np.uint8)
    half = FRAME // 2
    lo = 0 if side < 0 else half
    x = int(rng.integers(lo, lo + half - BAR_WIDTH + 1))
    top = int(rng.integers(0, FRAME // 4))
    bottom = int(rng.integers(3 * FRAME // 4, FRAME + 1))
    frame[top:bottom, x:x + BAR_WIDTH] = rng.integers(200, 256, 3, dtype=np.uint8)
    return frame


def reward_for(side: int, steer: float) -> float:
    return 1.0 if np.sign(steer) == side else -1.0


class BarSideEnv(gym.Env):
    """Steer towards the bright bar: +1 for the right side, -1 for the wrong one (or none)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None) -> None:
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0, 255, (FRAME, FRAME, 3), np.uint8)
        self.action_space = spaces.Box(np.array([-1.0, 0.0, 0.0], np.float32),
                                       np.array([1.0, 1.0, 1.0], np.float32))
        self.side = 1
        self.steps = 0
        self.frame = np.zeros((FRAME, FRAME, 3), np.uint8)

    def _next(self) -> np.ndarray:
        self.side = 1 if self.np_random.random() < 0.5 else -1
        self.frame = draw_frame(self.side, self.np_random)
        return self.frame.copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.steps = 0
        return self._next(), {"side": self.side}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"bad action {action!r}")
        reward = reward_for(self.side, float(a[0]))
        self.steps += 1
        obs = self._next()
        truncated = self.steps >= EPISODE_STEPS
        return obs, reward, False, truncated, {"side": self.side, "steps": self.steps}

    def render(self):
        return self.frame.copy()


def register_env() -> None:
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point=BarSideEnv)


register_env()


def tiny_config(algorithm: str, **overrides: Any) -> dict[str, Any]:
    """A config dict that trains `algorithm` on BarSide-v0 in a few thousand steps."""
    base: dict[str, Any] = {
        "algorithm": algorithm,
        "env": {"source": SOURCE, "size": 56, "stack": 2,
                "discrete": {"steer": 3, "accel": 1, "brake": 1}},
        "network": {"width": 0.25, "features": 64, "hidden": 64},
        "num_max_steps": EPISODE_STEPS,
        "total_steps": 1500,
        "discount_factor": 0.5,
        "training_interval": 1,
        "start_training_at": 100,
        "evaluation_samples": 1,
        "eval_interval": 0,
        "snapshot_interval": 10,
        "replay_memory": {"mode": "buffer", "memory_size": 2000, "sample_size": 32},
        "loss": "huber",
        "clip_grad_norm": 10.0,
        "seed": 0,
    }
    if algorithm in ("dqn", "ddqn", "d3qn"):
        base["network"]["dueling"] = algorithm == "d3qn"
        base["target_update_interval"] = 50
        base["optimizer"] = {"optimizer": "adam", "learning_rate": 1e-3}
        base["strategy"] = {"method": "epsilon_greedy", "epsilon": 1.0,
                            "epsilon_decay_method": "linear", "epsilon_decay": 1.0 / 800,
                            "epsilon_decay_per_step": True, "min_epsilon": 0.05}
    else:
        base["critic"] = {"hidden": 64}
        base["soft_target_update_rate"] = 0.05
        base["actor_optimizer"] = {"optimizer": "adam", "learning_rate": 1e-3}
        base["critic_optimizer"] = {"optimizer": "adam", "learning_rate": 1e-3}
        base["loss"] = "mse"
        if algorithm == "ddpg":
            base["strategy"] = {"method": "ornstein_uhlenbeck", "epsilon": 1.0,
                                "epsilon_decay_method": "none", "min_epsilon": 0.0,
                                "theta": [0.6, 1.0, 1.0], "mu": [0.0, 0.5, 0.0],
                                "sigma": [0.6, 0.1, 0.05]}
        else:
            base["strategy"] = {"method": "gaussian", "epsilon": 1.0,
                                "epsilon_decay_method": "none", "min_epsilon": 0.0,
                                "sigma": [0.5, 0.1, 0.05]}
            base["td3"] = {"policy_noise": 0.2, "noise_clip": 0.5, "policy_delay": 2}
    for dotted, value in overrides.items():
        cur = base
        keys = dotted.split(".")
        for k in keys[:-1]:
            cur = cur.setdefault(k, {})
        cur[keys[-1]] = value
    return base


def make_config(algorithm: str, **overrides: Any) -> TrainConfig:
    return validate_config(tiny_config(algorithm, **overrides), f"<{algorithm} test config>")


def greedy_accuracy(act, n: int = 400, seed: int = 12345, stack: int = 2,
                    size: int = 56) -> float:
    """Share of fresh frames (never seen in training) on which `act` steers to the bar's side.

    `act` maps a stacked `(stack, size, size)` observation to a steer value.
    """
    from pixeldrive.envs.preprocess import preprocess_frame

    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(n):
        sides = rng.choice([-1, 1], size=stack)
        frames = [preprocess_frame(draw_frame(int(s), rng), size) for s in sides]
        obs = np.stack(frames)
        hits += reward_for(int(sides[-1]), float(act(obs))) > 0
    return hits / n
