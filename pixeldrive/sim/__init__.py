"""The built-in racing sim: tracks, car physics, offscreen rendering, a scripted expert.

Nothing here knows about gymnasium; `pixeldrive.envs` wraps it as `pixeldrive/Race-v0`.
"""

from .car import CarParams, CarState
from .expert import Expert, expert_lap, speed_profile
from .render import CAMERAS, Camera, CameraSpec
from .scene import TrackScene, get_scene
from .track import DIFFICULTIES, NAMED_TRACKS, Track, generate_track, get_track, named_track
from .world import RANGE_ANGLES_DEG, GroundTruth, RaceSim

__all__ = [
    "CAMERAS", "DIFFICULTIES", "NAMED_TRACKS", "RANGE_ANGLES_DEG", "Camera", "CameraSpec",
    "CarParams", "CarState", "Expert", "GroundTruth", "RaceSim", "Track", "TrackScene",
    "expert_lap", "generate_track", "get_scene", "get_track", "named_track", "speed_profile",
]
