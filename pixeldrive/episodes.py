"""One episode of any gymnasium env driven by an action function, and its statistics.

Every loop that drives whole episodes (the sim demo, `play`, evaluation, recording, dataset
replay, the benchmarks) runs them through `run_episode`, so return, speed, off-road and the
reason an episode ended are counted one way. What a caller does besides (write a dataset,
a video, print status) hangs on its callbacks.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

# the action function every driver is: a policy, a scripted controller, a person's keys
Controller = Callable[[Any], Any]


@dataclass(frozen=True, slots=True)
class Step:
    """One env step as `on_step` sees it: `index` counts from 1; `obs` is the observation
    the step returned (the next one the action function sees)."""

    index: int
    action: Any
    obs: Any
    reward: float
    terminated: bool
    truncated: bool
    info: Mapping[str, Any]


@dataclass
class EpisodeStats:
    """What one episode came to. `info` is its last step's info (the reset's before any
    step); the sim's figures (track, laps, lap times) are read from it, so an env without them
    gives None there. `seconds` and `step_seconds` (the wall time of each `act` + `env.step`)
    are measured only with `run_episode(timed=True)`."""

    episode: int = 0
    steps: int = 0
    total_reward: float = 0.0
    off_track: bool = False  # the car was off the road at some step
    terminated: bool = False
    truncated: bool = False
    info: Mapping[str, Any] = field(default_factory=dict)
    speeds: list[float] = field(default_factory=list, repr=False)  # m/s, steps that report one
    seconds: float | None = None
    step_seconds: list[float] | None = field(default=None, repr=False)

    def add(self, reward: float, info: Mapping[str, Any]) -> None:
        """Count one step's reward and info."""
        self.steps += 1
        self.total_reward += float(reward)
        if "speed" in info:
            self.speeds.append(float(info["speed"]))
        self.off_track |= bool(info.get("off_track", False))
        self.info = info

    @property
    def termination(self) -> str | None:
        """Why the env ended the episode (`info["termination"]`: off_track, stuck, …), or None."""
        return self.info.get("termination")

    @property
    def mean_speed(self) -> float | None:
        return float(np.mean(self.speeds)) if self.speeds else None

    @property
    def max_speed(self) -> float | None:
        return float(np.max(self.speeds)) if self.speeds else None

    @property
    def track_seed(self) -> int | str | None:
        return self.info.get("track_seed")

    @property
    def laps_done(self) -> float | None:
        """Laps driven, fractions included (the sim's `laps_done`)."""
        return self.info.get("laps_done")

    @property
    def lap_time(self) -> float | None:
        """The first completed lap's time (s), if any."""
        laps = self.info.get("lap_times")
        return laps[0] if laps else None

    @property
    def lap_completed(self) -> bool:
        """A lap completed without ever leaving the road on the way."""
        return bool(self.info.get("lap", 0) >= 1 and not self.off_track)

    def as_dict(self) -> dict[str, Any]:
        """The figures `pixeldrive sim --json` prints for an episode."""
        return {"episode": self.episode, "track_seed": self.track_seed,
                "steps": self.info.get("steps", self.steps), "sim_time": self.info.get("time"),
                "laps_done": self.laps_done, "lap_time": self.lap_time,
                "mean_speed": self.mean_speed, "max_speed": self.max_speed,
                "total_reward": self.total_reward, "off_track": self.off_track,
                "termination": self.termination}


def run_episode(env: gym.Env, act: Controller, *, episode: int = 0, seed: int | None = None,
                options: Mapping[str, Any] | None = None,
                on_reset: Callable[[Any, Mapping[str, Any]], None] | None = None,
                on_frame: Callable[[np.ndarray], None] | None = None,
                on_step: Callable[[Step, EpisodeStats], None] | None = None,
                timed: bool = False) -> EpisodeStats:
    """Reset `env` (with `seed` and `options`) and step it with `act(obs)` until it
    terminates or truncates.

    `on_reset(obs, info)` runs after the reset; `on_frame(env.render())` before every step (a
    video of what the action function saw); `on_step(step, stats)` after every step, with the
    statistics so far. With `timed`, the episode's wall time and each step's are measured.
    An exception, Ctrl-C included, propagates from wherever it is raised.
    """
    obs, info = env.reset(seed=seed, options=dict(options) if options else None)
    stats = EpisodeStats(episode=episode, info=info, step_seconds=[] if timed else None)
    if on_reset is not None:
        on_reset(obs, info)
    start = time.perf_counter()
    done = False
    while not done:
        if on_frame is not None:
            on_frame(env.render())
        t = time.perf_counter()
        action = act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        if stats.step_seconds is not None:
            stats.step_seconds.append(time.perf_counter() - t)
        stats.add(reward, info)
        done = bool(terminated or truncated)
        stats.terminated, stats.truncated = bool(terminated), bool(truncated)
        if on_step is not None:
            on_step(Step(stats.steps, action, obs, float(reward), bool(terminated),
                         bool(truncated), info), stats)
    if timed:
        stats.seconds = time.perf_counter() - start
    return stats


def run_episodes(env: gym.Env, act: Controller, episodes: int, *, seed: int | None = None,
                 on_episode: Callable[[EpisodeStats], None] | None = None,
                 **kwargs: Any) -> list[EpisodeStats]:
    """`episodes` episodes of `run_episode`, episode k reset with `seed + k` when a seed is
    given; `on_episode(stats)` after each; other keywords go to `run_episode`."""
    results = []
    for k in range(episodes):
        stats = run_episode(env, act, episode=k, seed=None if seed is None else seed + k,
                            **kwargs)
        results.append(stats)
        if on_episode is not None:
            on_episode(stats)
    return results
