"""The end-of-run report: a JSON summary and a plot against env steps of the return per episode
with its 100-episode mean, the held-out evaluations, and the loss, exploration and throughput
where the run logged them, redrawn by `pixeldrive report RUN`."""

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


def throughput(episodes: list[dict[str, Any]]) -> list[tuple[int, float]]:
    """(env steps, env steps per wall-clock second since the previous episode's end), from the
    second episode on; evaluations and checkpoints fall inside these seconds. A resume (the
    clock restarting lower) gives no point."""
    out = []
    for a, b in zip(episodes, episodes[1:], strict=False):
        dt = b["wall_time"] - a["wall_time"]
        if dt > 0 and b["steps"] > a["steps"]:
            out.append((b["steps"], (b["steps"] - a["steps"]) / dt))
    return out


def panels(episodes: list[dict[str, Any]], evals: list[dict[str, Any]]) -> list[str]:
    """The report's panels, in order: the return always; the others where the run logged them."""
    names = ["return"]
    if evals:
        names.append("evaluation")
    if any(e.get("loss") is not None for e in episodes):
        names.append("loss")
    if any(e.get("exploration") is not None for e in episodes):
        names.append("exploration")
    if throughput(episodes):
        names.append("throughput")
    return names


def plot(run_dir: Path, summary: dict[str, Any]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes = read_jsonl(run_dir / "episodes.jsonl")
    evals = summary["evaluations"]
    names = panels(episodes, evals)
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.8 * rows), squeeze=False)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    steps = [e["steps"] for e in episodes]
    for ax, name in zip(axes.flat, names, strict=False):  # (the grid may have spare axes)
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        if name == "return":
            if episodes:
                ax.plot(steps, [e["return"] for e in episodes], lw=0.6, alpha=0.5,
                        label="return")
                ax.plot(steps, [e["mean100"] for e in episodes], lw=1.8,
                        label="100-episode mean")
                ax.legend(loc="upper left")
            ax.set_ylabel("return")
            ax.set_title(f"{run_dir.name}: return per episode")
        elif name == "evaluation":
            x = [e["steps"] for e in evals]
            ax.plot(x, [e["mean_progress"] for e in evals], "o-", label="mean progress (laps)")
            ax.plot(x, [e["lap_completion_rate"] for e in evals], "s-",
                    label="lap completion rate")
            ax.set_title("held-out tracks, no exploration")
            ax.legend(loc="upper left")
        elif name == "loss":
            pts = [(e["steps"], e["loss"]) for e in episodes if e.get("loss") is not None]
            ax.plot(*zip(*pts, strict=True), lw=1.0)
            ax.set_yscale("log" if all(v > 0 for _, v in pts) else "linear")
            ax.set_title("loss (last 100 updates; DDPG/TD3: critic)")
        elif name == "exploration":
            pts = [(e["steps"], e["exploration"]) for e in episodes
                   if e.get("exploration") is not None]
            ax.plot(*zip(*pts, strict=True), lw=1.2)
            ax.set_title("exploration (ε, or the noise scale)")
        else:
            ax.plot(*zip(*throughput(episodes), strict=True), lw=0.8)
            ax.set_ylabel("env steps / s")
            ax.set_title("throughput (wall clock, evaluations included)")
    fig.tight_layout()
    out = run_dir / "report.png"
    tmp = run_dir / ".report.tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out
