"""Figures across training seeds as Agarwal et al. (2021, "Deep RL at the edge of the
statistical precipice") recommend, and as their `rliable` package computes them: the
interquartile mean (IQM) of a runs × tasks score matrix, with a 95 % stratified bootstrap
confidence interval (runs resampled with replacement within each task, percentile method).

Here a run is a training seed and a task a group of test tracks (normal, mirrored, hard): a
seed's score on a task is its lap completion rate on those tracks, or its speed against the
expert's on the tracks it lapped.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np


def iqm(scores: Any) -> float:
    """The mean of the middle half of all the scores (`scipy.stats.trim_mean(·, 0.25)`:
    ⌊n/4⌋ cut from each end), robust to an outlying run yet less noisy than the median."""
    a = np.sort(np.asarray(scores, dtype=float).ravel())
    if a.size == 0:
        raise ValueError("iqm of no scores")
    cut = int(0.25 * a.size)
    return float(a[cut:a.size - cut].mean())


def stratified_bootstrap_ci(scores: Any, statistic: Callable[[np.ndarray], float] = iqm,
                            reps: int = 2000, confidence: float = 0.95,
                            seed: int = 0) -> tuple[float, float]:
    """The percentile interval of `statistic` over `reps` resamplings of a runs × tasks
    matrix, each task's column resampled over runs on its own (NaN: a run without a score
    on that task, left out of that column). One run gives an interval of no width: there is
    nothing to resample, which says only that one seed cannot show the spread over seeds."""
    m = np.asarray(scores, dtype=float)
    if m.ndim == 1:
        m = m[:, None]
    columns = [c[~np.isnan(c)] for c in m.T]
    columns = [c for c in columns if c.size]
    if not columns:
        raise ValueError("a bootstrap of no scores")
    rng = np.random.default_rng(seed)
    stats = np.empty(reps)
    for r in range(reps):
        stats[r] = statistic(np.concatenate([c[rng.integers(0, c.size, c.size)]
                                             for c in columns]))
    tail = (1.0 - confidence) / 2 * 100
    lo, hi = np.percentile(stats, [tail, 100 - tail])
    return float(lo), float(hi)


def seed_scores(rows_by_seed: Mapping[str, Sequence[Mapping[str, Any]]], groups: Sequence[str],
                metric: str) -> np.ndarray:
    """The seeds × groups matrix of one metric from per-track rows (each with `group`,
    `lap_completed` and, where measured, `speed_vs_expert`): `laps` the lap completion rate,
    `speed` the mean speed against the expert over the tracks lapped (NaN where none was)."""
    out = np.full((len(rows_by_seed), len(groups)), np.nan)
    for i, rows in enumerate(rows_by_seed.values()):
        for j, g in enumerate(groups):
            mine = [r for r in rows if r["group"] == g]
            if metric == "laps":
                vals = [float(r["lap_completed"]) for r in mine]
            elif metric == "speed":
                vals = [r["speed_vs_expert"] for r in mine
                        if r["lap_completed"] and r.get("speed_vs_expert") is not None]
            else:
                raise ValueError(f"metric must be 'laps' or 'speed', got {metric!r}")
            if vals:
                out[i, j] = float(np.mean(vals))
    return out


def aggregate(rows_by_seed: Mapping[str, Sequence[Mapping[str, Any]]],
              groups: Sequence[str], reps: int = 2000) -> dict[str, Any]:
    """IQM, 95 % CI, mean and worst seed of lap completion and of speed vs the expert,
    over all groups (the stratified bootstrap) and per group, from per-seed per-track rows."""
    out: dict[str, Any] = {"seeds": len(rows_by_seed)}
    names = list(rows_by_seed)
    for metric in ("laps", "speed"):
        m = seed_scores(rows_by_seed, groups, metric)
        out[metric] = _figures(m, names, reps)
        out[metric]["by_group"] = {g: _figures(m[:, [j]], names, reps)
                                   for j, g in enumerate(groups)}
    return out


def _figures(m: np.ndarray, names: list[str], reps: int) -> dict[str, Any]:
    values = m[~np.isnan(m)]
    if values.size == 0:
        return {"iqm": None, "ci95": None, "mean": None, "worst_seed": None}
    # a seed's mean over its groups; one with no score anywhere (never lapped) ranks last
    per_seed = np.array([row[~np.isnan(row)].mean() if (~np.isnan(row)).any() else -np.inf
                         for row in m])
    worst = int(np.argmin(per_seed))
    return {"iqm": iqm(values), "ci95": list(stratified_bootstrap_ci(m, reps=reps)),
            "mean": float(values.mean()), "worst_seed": names[worst],
            "worst_seed_mean": None if np.isinf(per_seed[worst]) else float(per_seed[worst])}
