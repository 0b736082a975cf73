"""Every frame source as a gymnasium env, and the wrappers around them."""

from .race import ACTION_HIGH, ACTION_LOW, STATE_FIELDS, RaceEnv, torcs_reward, validate_action
from .stack import FrameStacker
from .wrappers import ControlDisturbance, Discretize1053, DiscretizeControls

__all__ = [
    "ACTION_HIGH", "ACTION_LOW", "STATE_FIELDS", "ControlDisturbance", "Discretize1053",
    "DiscretizeControls",
    "FrameStacker", "RaceEnv", "torcs_reward", "validate_action",
]
