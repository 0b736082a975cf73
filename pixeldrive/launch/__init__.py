"""Launching a game from its profile: a private home, config edits, a virtual display."""

from .game import GameLauncher, LaunchError, available_tracks, check_installed, resolve_track
from .params import ParamEdit, ParamsError, ParamsFile, apply_edits

__all__ = ["GameLauncher", "LaunchError", "ParamEdit", "ParamsError", "ParamsFile",
           "apply_edits", "available_tracks", "check_installed", "resolve_track"]
