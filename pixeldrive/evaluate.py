"""Evaluation without exploration on held-out tracks: return, progress, laps, speed."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import lru_cache
from typing import Any

import gymnasium as gym
import numpy as np

from .episodes import EpisodeStats, Step, run_episode
from .sim import expert_lap, get_track
from .sim.track import mirrored_base

EVAL_SEED = 10_000  # the reset seed of every evaluation's first episode (training's and tests')


def eval_rank(result: Mapping[str, Any]) -> list[float]:
    """How a run's evaluations are ranked for its `best` checkpoint (compared as lists): laps
    completed first; at equal laps, the faster, if it laps at all; then the return. Speed, not
    the return, breaks the tie because a lap's return hardly depends on its pace: the speed
    reward per step, summed over the steps a lap takes, comes to about the lap's length."""
    laps = float(result.get("lap_completion_rate") or 0.0)
    speed = float(result.get("mean_speed") or 0.0) if laps > 0 else 0.0
    return [laps, speed, float(result["mean_return"])]


@lru_cache(maxsize=256)
def expert_mean_speed(track_seed: int | str, difficulty: str, action_repeat: int) -> float:
    """The expert's mean speed over one lap of a track (m/s): the reference for speed_vs_expert."""
    return float(expert_lap(get_track(track_seed, difficulty), substeps=action_repeat)
                 ["mean_speed"])


def evaluate(env: gym.Env, act: Callable[[np.ndarray], Any], episodes: int,
             track_seeds: list[int] | None = None, seed: int = 0,
             difficulty: str = "normal", action_repeat: int = 5,
             on_episode: Callable[[int, dict[str, Any]], None] | None = None,
             on_step: Callable[[Step, EpisodeStats], None] | None = None) -> dict[str, Any]:
    """Run `episodes` greedy episodes; episode i drives track_seeds[i % len] when given.
    `on_episode(i, row)` is called after each, with its row of `per_episode`; `on_step` is
    `run_episode`'s (e.g. `failures.FailureRecorder.step`).

    A lap counts as completed only if the car never left the road on the way.
    """
    rows = []
    for i in range(episodes):
        options = {"track_seed": track_seeds[i % len(track_seeds)]} if track_seeds else None
        st = run_episode(env, act, episode=i, seed=seed + i, options=options, on_step=on_step)
        info = st.info
        row = {"track_seed": st.track_seed, "return": st.total_reward,
               "progress": float(info.get("laps_done", 0.0)), "lap_completed": st.lap_completed,
               "mean_speed": st.mean_speed or 0.0, "off_track": st.off_track,
               "steps": int(info.get("steps", st.steps)), "termination": st.termination}
        if row["track_seed"] is not None and "speed" in info:
            ref = expert_mean_speed(row["track_seed"], difficulty, action_repeat)
            row["speed_vs_expert"] = row["mean_speed"] / ref if ref > 0 else 0.0
        rows.append(row)
        if on_episode is not None:
            on_episode(i, row)

    result = {**summarize(rows), "per_episode": rows}
    # tracks both ways round: the figures of each direction too, as one mean hides a policy
    # that only turns one way
    is_mirrored = [mirrored_base(r["track_seed"]) is not None for r in rows]
    if 0 < sum(is_mirrored) < len(rows):
        result["by_direction"] = {
            "as_generated": summarize([r for r, m in zip(rows, is_mirrored, strict=True) if not m]),
            "mirrored": summarize([r for r, m in zip(rows, is_mirrored, strict=True) if m])}
    return result


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The means over evaluation episodes (rows as `evaluate` makes them)."""
    def mean(key: str) -> float | None:
        vals = [r[key] for r in rows if key in r]
        return float(np.mean(vals)) if vals else None  # None, not NaN: strict JSON has no NaN

    return {
        "episodes": len(rows), "mean_return": mean("return"), "mean_progress": mean("progress"),
        "lap_completion_rate": mean("lap_completed"), "mean_speed": mean("mean_speed"),
        "off_track_rate": mean("off_track"), "speed_vs_expert": mean("speed_vs_expert"),
    }
