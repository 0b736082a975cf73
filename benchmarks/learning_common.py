"""What the learning benchmark's runners share: the metrics of a curve point, the entries'
configs, and reading their logs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import yaml

from pixeldrive.config import load_config
from pixeldrive.evaluate import EVAL_SEED, eval_rank  # noqa: F401  (the runners import it here)

METRICS = ("lap_completion_rate", "mean_progress", "mean_speed", "off_track_rate",
           "mean_return", "speed_vs_expert")
# pick_*: the same evaluation on the --pick-tracks, which choose a run's best checkpoint
PICK = ("pick_lap_completion_rate", "pick_mean_speed", "pick_mean_return")
PICKED = tuple(k.removeprefix("pick_") for k in PICK)  # the evaluation's names for them
CURVE = ("steps", "train_wall_s", "updates", *METRICS, "eval_wall_s", *PICK)


def parse_sets(items: list[str], entry: str) -> dict[str, Any]:
    """`KEY=VALUE` for every entry, `ENTRY:KEY=VALUE` for one; values are YAML."""
    if bad := [i for i in items if "=" not in i]:
        raise SystemExit(f"expected [ENTRY:]KEY=VALUE, got {bad[0]!r}")
    split = [(*k.strip().rpartition(":")[::2], v) for k, v in (i.split("=", 1) for i in items)]
    return {key: yaml.safe_load(raw) for scope, key, raw in split if scope in ("", entry)}


def train_config(preset: str, args: argparse.Namespace, seed: int, extra: dict[str, Any]):
    if extra.get("demonstrations") == "DEMOS":
        if not args.demos:
            raise SystemExit("the *-demos entries need --demos DATASET (pixeldrive record)")
        extra = {**extra, "demonstrations": {"dataset": str(Path(args.demos).resolve()),
                                             "pretrain_updates": args.demo_updates,
                                             "batch_size": 64, "bc_weight": args.demo_bc}}
    return load_config(preset, {
        "total_steps": args.steps, "seed": seed, "eval_interval": args.eval_interval,
        "evaluation_samples": args.eval_episodes, "env.track_seeds": args.train_tracks,
        "env.eval_track_seeds": args.eval_tracks, "env.difficulty": args.difficulty,
        "device": args.device, "num_threads": args.threads or None, **extra})


def curve_row(row: dict[str, Any], pick: dict[str, Any] | None = None) -> dict[str, Any]:
    """A row of evals.jsonl as a curve point, with the same step's evaluation on the pick
    tracks if there was one; the Trainer's clock names are translated."""
    row = {"train_wall_s": row.get("train_time"), "eval_wall_s": row.get("eval_seconds"), **row}
    if pick is not None:
        row.update({f"pick_{k}": pick.get(k) for k in PICKED})
        row["eval_wall_s"] = (row["eval_wall_s"] or 0.0) + (pick.get("eval_seconds") or 0.0)
    return {k: row.get(k) for k in CURVE}


def read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def pick_score(row: dict[str, Any]) -> list[float] | None:
    """How the Trainer ranks evaluations for `checkpoints/best` (`eval_rank`), here on the pick
    tracks; None for a point evaluated without them. A point from before the pick's speed was
    recorded (no `pick_mean_speed`) ranks by laps, then return, as its run did."""
    if row.get("pick_mean_return") is None:
        return None
    return eval_rank({k: row.get(f"pick_{k}") for k in PICKED})
