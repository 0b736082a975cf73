"""The reward formulas of speed, heading and lane position: one definition for the sim's
reward (`envs.race`, from its ground truth) and for the estimate read off frames
(`RewardEstimator`)."""

from __future__ import annotations

import math
from collections.abc import Callable

RewardFormula = Callable[[float, float, float], float]  # (speed/unit, angle, track_pos)


def torcs_formula(v: float, angle: float, track_pos: float) -> float:
    """speed·cos(angle) − |speed·sin(angle)| − speed·|track_pos|, the sim's reward."""
    return v * math.cos(angle) - abs(v * math.sin(angle)) - v * abs(track_pos)


def progress_formula(v: float, angle: float, track_pos: float) -> float:
    """speed along the road: speed·cos(angle)."""
    return v * math.cos(angle)


FORMULAS: dict[str, RewardFormula] = {"torcs": torcs_formula, "progress": progress_formula}
