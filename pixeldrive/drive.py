"""Driving the sim with a scripted controller: the `pixeldrive sim` demo and its video."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from .envs.race import RaceEnv
from .episodes import EpisodeStats, run_episodes
from .sim import Expert

CONTROLLERS = ("expert", "random", "zero")


class VideoWriter:
    """An mp4 written to a temporary name and renamed on close, so no half file remains."""

    def __init__(self, path: str | os.PathLike, fps: float, size: tuple[int, int]) -> None:
        self.path = Path(path)
        if self.path.parent and not self.path.parent.exists():
            raise FileNotFoundError(f"video folder {self.path.parent} does not exist")
        self._tmp = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix or '.mp4'}")
        self._writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
        if not self._writer.isOpened():
            raise RuntimeError(f"cannot open a video writer for {self.path} (codec mp4v)")
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        self._writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        self._writer.release()
        if keep and self.frames:
            os.replace(self._tmp, self.path)
        elif self._tmp.exists():
            self._tmp.unlink()


def make_controller(name: str, env: RaceEnv, seed: int | None
                    ) -> Callable[[np.ndarray], np.ndarray]:
    """A function of the observation giving the next action (scripted ones ignore it)."""
    if name == "expert":
        cache: dict = {}

        def expert_action(obs: np.ndarray) -> np.ndarray:
            track = env.sim.track
            if cache.get("track") is not track:
                cache["track"], cache["expert"] = track, Expert(track, env.sim.params)
            return np.array(cache["expert"].act(env.sim), np.float32)
        return expert_action
    if name == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: rng.uniform(env.action_space.low, env.action_space.high).astype(
            np.float32)
    if name == "zero":
        return lambda obs: np.zeros(3, np.float32)
    raise ValueError(f"unknown controller {name!r}; choose one of {CONTROLLERS}")


def sim_demo(controller: str = "expert", episodes: int = 1, video: str | None = None,
             track_seed: int | str = 0, difficulty: str = "normal", camera: str = "chase",
             seed: int | None = 0, laps: int = 1, max_steps: int = 3000,
             on_episode: Callable[[EpisodeStats], None] | None = None) -> list[EpisodeStats]:
    """Drive the sim with a scripted controller; write a video of every episode if asked."""
    env = RaceEnv(track_seed=track_seed, difficulty=difficulty, camera=camera, laps=laps,
                  max_steps=max_steps, render_mode="rgb_array" if video else None)
    act = make_controller(controller, env, seed)
    writer = VideoWriter(video, env.metadata["render_fps"], env.render_size) if video else None
    try:
        results = run_episodes(env, act, episodes, seed=seed, on_episode=on_episode,
                               on_frame=writer.write if writer else None)
    except BaseException:
        if writer:
            writer.close(keep=writer.frames > 0)
        raise
    if writer:
        writer.close()
    return results
