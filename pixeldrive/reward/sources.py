"""Reward sources of `pixeldrive/Screen-v0`: what a frame captured from a game is worth.

A reward source scores raw captured frames one at a time and may end the episode; the screen
env calls it after every capture. Two ship, named after a profile's `reward.source`:
`ConstantRewardSource` (a fixed reward and a still-picture detector, for any game) and
`EstimatorRewardSource` (`RewardEstimator` read off the picture). The gymnasium wrapper
`EstimatedReward` is the other adapter of the same estimator, for envs with their own reward.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import cv2
import numpy as np

from ..envs.preprocess import preprocess_frame
from .estimator import RewardEstimator
from .hud import HudReader, HudSpeed
from .surface import SurfaceDetector

if TYPE_CHECKING:
    from ..games import RewardConfig

_STUCK_SIZE = 64  # side of the gray thumbnail the stuck detector compares


@dataclass(frozen=True)
class RewardSignal:
    """What a reward source says about one frame."""

    reward: float
    terminated: bool = False
    reason: str | None = None
    info: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class RewardSource(Protocol):
    """Scores captured frames: `reset()` at each episode, then one call per frame.

    The frame of `reset()` is scored too, and its answer ignored, so that a source comparing
    consecutive frames (speed from motion, a still picture) has a first one.
    """

    def reset(self) -> None: ...

    def __call__(self, frame: np.ndarray) -> RewardSignal | float: ...


RewardLike = RewardSource | Callable[[np.ndarray], "RewardSignal | float"]


class ConstantRewardSource:
    """`value` per step; the episode ends once the picture barely changes for `stuck_steps`.

    A car that is stopped, crashed into a wall or sitting in a menu shows the same picture
    frame after frame; the mean absolute gray change of a small thumbnail under `threshold`
    is that, in any game, without knowing anything about it.
    """

    def __init__(self, value: float = 0.0, stuck_steps: int = 50, threshold: float = 0.5,
                 surface: SurfaceDetector | None = None) -> None:
        if stuck_steps < 1:
            raise ValueError(f"stuck_steps must be at least 1, got {stuck_steps}")
        self.value, self.stuck_steps, self.threshold = float(value), stuck_steps, threshold
        self.surface = surface  # reports off_road in the info; the reward stays `value`
        self.reset()

    def reset(self) -> None:
        self._previous: np.ndarray | None = None
        self.still_steps = 0

    def __call__(self, frame: np.ndarray) -> RewardSignal:
        small = cv2.resize(preprocess_frame(frame, _STUCK_SIZE * 2), (_STUCK_SIZE, _STUCK_SIZE),
                           interpolation=cv2.INTER_AREA).astype(np.int16)
        change = float("inf") if self._previous is None else float(
            np.abs(small - self._previous).mean())
        self._previous = small
        self.still_steps = self.still_steps + 1 if change < self.threshold else 0
        stuck = self.still_steps >= self.stuck_steps
        info: dict[str, Any] = {"picture_change": change, "still_steps": self.still_steps}
        if self.surface is not None and frame.ndim == 3:
            info["off_road"] = self.surface.off_road(frame)
        return RewardSignal(self.value, stuck, "stuck" if stuck else None, info)


class EstimatorRewardSource:
    """`RewardEstimator` as a reward source: its reward, and episode ends for off-road (after
    the profile's grace, with its penalty) and stuck."""

    def __init__(self, cfg: RewardConfig, hud: HudReader | None = None) -> None:
        self.cfg = cfg
        extra: dict[str, Any] = {}
        if cfg.surface is not None:
            extra["surface"] = SurfaceDetector(**cfg.surface)
        if hud is not None and "speed" in hud.fields and "speedometer" not in cfg.options:
            # the profile's HUD speed read-out, where it has one, is the speed
            extra["speedometer"] = HudSpeed(hud)
        self.estimator = RewardEstimator(**cfg.options, **extra)
        self._offroad = 0

    def reset(self) -> None:
        self.estimator.reset()
        self._offroad = 0

    def __call__(self, frame: np.ndarray) -> RewardSignal:
        est = self.estimator.update(frame)
        info = {k: getattr(est, k) for k in ("speed", "track_pos", "angle", "confidence",
                                             "off_road", "stuck") if hasattr(est, k)}
        self._offroad = self._offroad + 1 if getattr(est, "off_road", False) else 0
        if self._offroad > self.cfg.offroad_grace:
            return RewardSignal(-self.cfg.offroad_penalty, True, "off_track", info)
        if getattr(est, "stuck", False):
            return RewardSignal(float(est.reward), True, "stuck", info)
        return RewardSignal(float(est.reward), False, None, info)


def make_reward_source(cfg: RewardConfig, hud: HudReader | None = None) -> RewardSource:
    """The reward source a profile's `reward` section names; `hud`, the profile's HUD reader,
    gives the estimator its speed."""
    if cfg.source == "estimator":
        return EstimatorRewardSource(cfg, hud)
    surface = SurfaceDetector(**cfg.surface) if cfg.surface is not None else None
    return ConstantRewardSource(cfg.value, cfg.stuck_steps, cfg.stuck_threshold, surface)
