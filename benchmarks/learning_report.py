"""The learning benchmark's output: per-run summaries, the console lines and table, the PNG
curves (progress against env steps and against training hours)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
from learning_common import pick_score


def summary(curve: list[dict[str, Any]]) -> dict[str, Any]:
    if not curve:
        return {}
    last = curve[-1]
    wall, updates = last["train_wall_s"], last["updates"]
    return {"env_steps": last["steps"], "train_wall_s": wall, "updates": updates,
            "updates_per_s": updates / wall if wall and updates is not None else None,
            "env_steps_per_s": last["steps"] / wall if wall else None,
            "final_lap_completion_rate": last["lap_completion_rate"],
            "final_mean_progress": last["mean_progress"],
            "final_speed_vs_expert": last["speed_vs_expert"],
            "best_mean_progress": max(r["mean_progress"] or 0.0 for r in curve),
            **picked(curve)}


def picked(curve: list[dict[str, Any]]) -> dict[str, Any]:
    """The held-out figures of the evaluation ranked best on the pick tracks (the run's
    `checkpoints/best`: the first of equals, as the Trainer keeps it), if there were any."""
    scored = [(score, i) for i, r in enumerate(curve) if (score := pick_score(r)) is not None]
    if not scored:
        return {}
    best = curve[max(scored, key=lambda t: (t[0], -t[1]))[1]]
    return {"picked_steps": best["steps"],
            "picked_lap_completion_rate": best["lap_completion_rate"],
            "picked_mean_progress": best["mean_progress"],
            "picked_speed_vs_expert": best["speed_vs_expert"]}


def fmt(v: Any, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def show(name: str, seed: int, r: dict[str, Any]) -> None:
    print(f"{name:>14} seed {seed}: {r['steps']:>7} steps {fmt(r['train_wall_s'], '8.0f')} s "
          f"{fmt(r['updates'], '>7')} updates | progress {fmt(r['mean_progress'])} laps, laps "
          f"{fmt(r['lap_completion_rate'], '.0%')}, off-road {fmt(r['off_track_rate'], '.0%')}, "
          f"speed/expert {fmt(r['speed_vs_expert'], '.2f')}, return "
          f"{fmt(r['mean_return'], '.1f')}" + (
              f" | pick tracks: laps {fmt(r['pick_lap_completion_rate'], '.0%')}, return "
              f"{fmt(r['pick_mean_return'], '.1f')}" if r.get("pick_mean_return") is not None
              else ""), flush=True)


def plot(results: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.6), sharey=True)
    for name, entry in results["entries"].items():
        curves = [s["curve"] for s in entry["seeds"].values() if s["curve"]]
        at = {}  # env steps -> the seeds' rows there
        for r in (r for c in curves for r in c if r["mean_progress"] is not None):
            at.setdefault(r["steps"], []).append(r)
        if not at:
            continue
        steps = sorted(at)
        prog = [[r["mean_progress"] for r in at[s]] for s in steps]
        hours = [np.mean([(r["train_wall_s"] or 0.0) / 3600 for r in at[s]]) for s in steps]
        for ax, x in zip(axes, (steps, hours), strict=True):
            (line,) = ax.plot(x, [np.mean(p) for p in prog], "o-", ms=3,
                              label=f"{name} ({len(curves)} seeds)")
            if len(curves) > 1:
                ax.fill_between(x, [min(p) for p in prog], [max(p) for p in prog],
                                color=line.get_color(), alpha=0.2)
    s = results["settings"]
    for ax, label in zip(axes, ("env steps", "wall-clock hours of training"), strict=True):
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"mean progress (laps), {s['eval_episodes']} episodes on {s['eval_tracks']}")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"pixeldrive/Race-v0 ({s['difficulty']}), held-out tracks, no exploration")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def table(results: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title="last evaluation on the held-out tracks, mean over seeds (picked laps: "
              "held-out laps of the evaluation best on --pick-tracks)")
    for col in ("entry", "seeds", "steps", "train h", "upd/s", "progress", "laps", "vs expert",
                "picked laps"):
        t.add_column(col, justify="left" if col == "entry" else "right")
    for name, entry in results["entries"].items():
        sums = [r["summary"] for r in entry["seeds"].values() if r.get("summary")]

        def mean(key: str, sums=sums) -> float | None:
            vals = [s[key] for s in sums if s.get(key) is not None]
            return float(np.mean(vals)) if vals else None

        t.add_row(name, str(len(sums)), fmt(mean("env_steps"), ",.0f"),
                  fmt(mean("train_wall_s") and mean("train_wall_s") / 3600, ".2f"),
                  fmt(mean("updates_per_s"), ".1f"), fmt(mean("final_mean_progress")),
                  fmt(mean("final_lap_completion_rate"), ".0%"),
                  fmt(mean("final_speed_vs_expert"), ".2f"),
                  fmt(mean("picked_lap_completion_rate"), ".0%"))
    # a log file gets the whole table, not one squeezed to 80 columns
    Console(width=None if sys.stdout.isatty() else 140).print(t)
