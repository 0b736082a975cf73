"""Where and why an agent failed a track: for every sim evaluation episode without a clean
lap, a strip of the last frames before it left the road, the speed / steer / brake trace of
the seconds before (CSV, and a PNG where matplotlib is installed), and a line that says where
(lap fraction, metres, the corner) and why (its termination; off the road: too fast for the
expert's speed there, or wide / inside at the expert's pace), gathered in a markdown page.

The recorder keeps only the last `TRACE_STEPS` steps of the episode under way, so it costs
a few hundred kilobytes whatever the episode's length, and writes files only for failures.
"""

from __future__ import annotations

import csv
import math
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import gymnasium as gym
import numpy as np

from .episodes import EpisodeStats, Step
from .sim.expert import speed_profile

STRIP_FRAMES = 8  # frames in the strip, ending at the step the car left the road
TRACE_STEPS = 100  # steps of trace before the off (10 s at the sim's 10 Hz)
STRAIGHT_RADIUS_M = 150.0  # a bend wider than this counts as a straight
TOO_FAST = 1.1  # above this share of the expert's speed at a point, the off is put on speed
TRACE_FIELDS = ("step", "speed_kmh", "steer", "accel", "brake", "track_pos", "progress",
                "off_track")


class FailureRecorder:
    """`step` as `run_episode`'s on_step; `episode_end(row)` after each episode (a row of
    `evaluate`'s), which writes the failure's files under `out_dir` and returns its entry."""

    def __init__(self, env: gym.Env, out_dir: Path, prefix: str = "") -> None:
        self.env, self.out_dir, self.prefix = env, Path(out_dir), prefix
        self.frames: deque[np.ndarray | None] = deque(maxlen=TRACE_STEPS)  # one a step
        self.trace: deque[dict[str, Any]] = deque(maxlen=TRACE_STEPS)

    def step(self, step: Step, stats: EpisodeStats) -> None:
        obs = np.asarray(step.obs)
        # what a pixel agent saw (its newest frame); a state agent's view is rendered
        frame = obs[-1] if obs.ndim == 3 and obs.dtype == np.uint8 else self.env.render()
        self.frames.append(None if frame is None else np.array(frame))
        steer, accel, brake = (float(v) for v in self._controls(step.action))
        info = step.info
        self.trace.append({"step": step.index, "speed_kmh": 3.6 * float(info.get("speed", 0.0)),
                           "steer": steer, "accel": accel, "brake": brake,
                           "track_pos": float(info.get("track_pos", 0.0)),
                           "progress": float(info.get("progress", 0.0)),
                           "off_track": bool(info.get("off_track", False))})

    def _controls(self, action: Any) -> np.ndarray:
        env = self.env
        while isinstance(env, gym.Wrapper):  # a discrete index → the controls it stands for
            if isinstance(env, gym.ActionWrapper):
                action = env.action(action)
            env = env.env
        return np.asarray(action, dtype=float).ravel()[:3]

    def episode_end(self, row: dict[str, Any]) -> dict[str, Any] | None:
        try:
            if row.get("lap_completed") or not self.trace:
                return None
            return self._write(row)
        finally:
            self.frames.clear()
            self.trace.clear()

    def _write(self, row: dict[str, Any]) -> dict[str, Any]:
        trace = list(self.trace)
        off = next((i for i, t in enumerate(trace) if t["off_track"]), len(trace) - 1)
        at = trace[off]
        name = f"{self.prefix}{row['track_seed']}"
        folder = self.out_dir / name
        folder.mkdir(parents=True, exist_ok=True)
        entry = {"track_seed": row["track_seed"], "termination": row.get("termination"),
                 "step": at["step"], "progress": at["progress"],
                 "speed_kmh": at["speed_kmh"], "track_pos": at["track_pos"],
                 **self._where_and_why(at, row.get("termination"))}
        frames = [f for f in list(self.frames)[max(0, off + 1 - STRIP_FRAMES): off + 1]
                  if f is not None]
        if frames:
            _write_strip(frames, folder / "strip.png")
            entry["strip"] = f"{name}/strip.png"
        shown = trace[: off + 1]
        with open(folder / "trace.csv", "w", newline="") as f:
            w = csv.DictWriter(f, TRACE_FIELDS)
            w.writeheader()
            w.writerows(shown)
        entry["trace_csv"] = f"{name}/trace.csv"
        if _plot_trace(shown, folder / "trace.png", f"track {row['track_seed']}: {entry['why']}"):
            entry["trace_png"] = f"{name}/trace.png"
        return entry

    def _where_and_why(self, at: dict[str, Any], termination: str | None) -> dict[str, Any]:
        base = self.env.unwrapped
        track, sim = getattr(base, "track", None), getattr(base, "sim", None)
        if track is None or sim is None:
            return {"where": f"{at['progress']:.0%} of the lap", "why": termination or "?"}
        i = int(at["progress"] * track.n) % track.n
        curv = float(track.curvature[i])
        radius = 1.0 / abs(curv) if abs(curv) > 1e-9 else math.inf
        bend = ("on a straight" if radius > STRAIGHT_RADIUS_M else
                f"in a {'left' if curv > 0 else 'right'}-hand bend of radius {radius:.0f} m")
        expert_kmh = 3.6 * float(speed_profile(track, sim.params)[i])
        where = f"{at['progress']:.0%} of the lap ({at['progress'] * track.length:.0f} m), {bend}"
        out = {"where": where, "expert_speed_kmh": expert_kmh,
               "corner_radius_m": None if math.isinf(radius) else radius}
        if termination != "off_track":
            out["why"] = {"stuck": "stopped: too slow for too long",
                          "time_limit": "out of time before the lap"}.get(termination,
                                                                          termination or "?")
        elif at["speed_kmh"] > TOO_FAST * expert_kmh:
            out["why"] = (f"too fast: {at['speed_kmh']:.0f} km/h where the expert drives "
                          f"{expert_kmh:.0f}")
        elif radius > STRAIGHT_RADIUS_M:
            out["why"] = f"drifted off the {'left' if at['track_pos'] > 0 else 'right'} edge"
        else:  # track_pos > 0 is the left edge; a left-hand bend's outside is the right one
            wide = (at["track_pos"] > 0) != (curv > 0)
            out["why"] = ("ran wide (outside edge)" if wide else "cut inside") + \
                f" at {at['speed_kmh']:.0f} km/h, the expert's pace {expert_kmh:.0f}"
        return out


def _write_strip(frames: Sequence[np.ndarray], path: Path) -> None:
    tiles = [cv2.cvtColor(f, cv2.COLOR_GRAY2BGR) if f.ndim == 2 else cv2.cvtColor(f, cv2.COLOR_RGB2BGR)
             for f in frames]
    h = min(t.shape[0] for t in tiles)
    tiles = [cv2.resize(t, (t.shape[1] * h // t.shape[0], h)) for t in tiles]
    gap = np.full((h, 2, 3), 255, np.uint8)
    strip = np.hstack([x for t in tiles for x in (t, gap)][:-1])
    cv2.imwrite(str(path), strip)


def _plot_trace(trace: list[dict[str, Any]], path: Path, title: str) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # the CSV says it all; the plot is a convenience
        return False
    t = [r["step"] / 10 for r in trace]  # seconds at 10 Hz
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 4), sharex=True)
    a.plot(t, [r["speed_kmh"] for r in trace], label="speed (km/h)")
    a.set_ylabel("km/h")
    for key in ("steer", "accel", "brake", "track_pos"):
        b.plot(t, [r[key] for r in trace], label=key)
    b.axhline(1, color="k", lw=0.5, ls=":")
    b.axhline(-1, color="k", lw=0.5, ls=":")
    b.set_xlabel("seconds (10 Hz steps)")
    b.legend(fontsize=7, ncol=4, loc="lower left")
    a.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def write_failure_page(entries: Sequence[dict[str, Any]], path: Path, title: str) -> None:
    """A markdown page of failures (entries as `episode_end` returns them, each with a
    `label`: the agent), linking each one's strip and trace, relative to the page."""
    lines = [f"# {title}", "", f"{len(entries)} failed tracks.", ""]
    if entries:
        lines += ["| agent | track | group | where | why | frames | trace |",
                  "|---|---|---|---|---|---|---|"]
        for e in entries:
            strip = f"![strip]({e['strip']})" if e.get("strip") else "-"
            trace = f"[png]({e['trace_png']})" if e.get("trace_png") else ""
            lines.append(f"| {e.get('label', '')} | {e['track_seed']} | {e.get('group', '')} | "
                         f"{e['where']} | {e['why']} | {strip} | {trace} "
                         f"[csv]({e['trace_csv']}) |")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
