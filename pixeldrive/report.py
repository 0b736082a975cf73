"""The end-of-run report: a JSON summary and a plot of return per episode with its 100-episode
mean (and the held-out evaluations), redrawn by `pixeldrive report RUN`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .fileio import atomic_write_text, read_jsonl

CURVE_FIELDS = ("steps", "mean_progress", "lap_completion_rate", "speed_vs_expert",
                "mean_return")


def eval_curve(run_dir: str | Path) -> list[dict[str, Any]]:
    """The held-out evaluations of a run, one row of `CURVE_FIELDS` per evaluation."""
    return [{k: e.get(k) for k in CURVE_FIELDS}
            for e in read_jsonl(Path(run_dir) / "evals.jsonl")]


def summarize(run_dir: Path) -> dict[str, Any]:
    episodes = read_jsonl(run_dir / "episodes.jsonl")
    evals = read_jsonl(run_dir / "evals.jsonl")
    returns = [e["return"] for e in episodes]
    summary: dict[str, Any] = {
        "run": str(run_dir), "episodes": len(episodes),
        "steps": episodes[-1]["steps"] if episodes else 0,
        "wall_time_s": episodes[-1]["wall_time"] if episodes else 0.0,
        "mean_return_last100": float(np.mean(returns[-100:])) if returns else None,
        "best_mean100": max((e["mean100"] for e in episodes), default=None),
        "evaluations": [{k: v for k, v in e.items() if k != "per_episode"} for e in evals],
    }
    if evals:
        summary["final_eval"] = summary["evaluations"][-1]
    return summary


def write_report(run_dir: str | Path) -> dict[str, Any]:
    """Write report.json and report.png into `run_dir`; returns the summary."""
    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").exists():
        raise FileNotFoundError(f"{run_dir} is not a run folder (no config.yaml)")
    summary = summarize(run_dir)
    atomic_write_text(run_dir / "report.json", json.dumps(summary, indent=2))
    plot(run_dir, summary)
    return summary


def plot(run_dir: Path, summary: dict[str, Any]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes = read_jsonl(run_dir / "episodes.jsonl")
    evals = summary["evaluations"]
    fig, axes = plt.subplots(1, 2 if evals else 1, figsize=(12 if evals else 7, 4.2),
                             squeeze=False)
    ax = axes[0][0]
    if episodes:
        x = [e["episode"] for e in episodes]
        ax.plot(x, [e["return"] for e in episodes], lw=0.6, alpha=0.5, label="return")
        ax.plot(x, [e["mean100"] for e in episodes], lw=1.8, label="100-episode mean")
    ax.set_xlabel("episode")
    ax.set_ylabel("return")
    ax.set_title(f"{run_dir.name}: return per episode")
    ax.grid(alpha=0.3)
    if episodes:
        ax.legend(loc="upper left")
    if evals:
        ax2 = axes[0][1]
        steps = [e["steps"] for e in evals]
        ax2.plot(steps, [e["mean_progress"] for e in evals], "o-", label="mean progress (laps)")
        ax2.plot(steps, [e["lap_completion_rate"] for e in evals], "s-",
                 label="lap completion rate")
        ax2.set_xlabel("env steps")
        ax2.set_title("held-out tracks, no exploration")
        ax2.grid(alpha=0.3)
        ax2.legend(loc="upper left")
    fig.tight_layout()
    out = run_dir / "report.png"
    tmp = run_dir / ".report.tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out
