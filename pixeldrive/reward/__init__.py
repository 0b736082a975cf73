"""Reward from pixels: speed, lane position, heading and episode ends estimated from frames.

Off the built-in sim there is no telemetry, so the reward a driving agent learns from must
be read off the picture. `RewardEstimator` is the entry point; `EstimatedReward` puts it in
front of any gymnasium env that shows a picture, and `EstimatorRewardSource` gives it to
`pixeldrive/Screen-v0` (`sources.py`: the screen env's reward sources).
"""

from .estimator import SIM_SPEED_CALIBRATION, Estimate, RewardEstimator
from .formula import FORMULAS, RewardFormula, progress_formula, torcs_formula
from .geometry import SIM_CAR_BOX, SIM_CHASE, GroundGrid, PinholeCamera, PointsCamera, ViewMask
from .lanes import LaneDetector, LaneEstimate, LaneSettings, RoadModel
from .sources import (
    ConstantRewardSource,
    EstimatorRewardSource,
    RewardLike,
    RewardSignal,
    RewardSource,
    make_reward_source,
)
from .speed import PixelChangeSpeed, SpeedCalibration, SpeedEstimate, fit_linear
from .speedometer import SpeedometerReader
from .wrapper import EstimatedReward

__all__ = [
    "FORMULAS", "SIM_CAR_BOX", "SIM_CHASE", "SIM_SPEED_CALIBRATION", "ConstantRewardSource",
    "Estimate", "EstimatedReward", "EstimatorRewardSource", "GroundGrid", "LaneDetector",
    "LaneEstimate", "LaneSettings", "PinholeCamera", "PixelChangeSpeed", "PointsCamera",
    "RewardEstimator", "RewardFormula", "RewardLike", "RewardSignal", "RewardSource",
    "RoadModel",
    "SpeedCalibration", "SpeedEstimate", "SpeedometerReader", "ViewMask", "fit_linear",
    "make_reward_source", "progress_formula", "torcs_formula",
]
