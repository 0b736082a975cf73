"""What both sides of benchmarks/train_throughput.py share: the matched settings, the timing
wrapper and the profile's buckets."""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pixeldrive.config import TrainConfig, load_config

BATCH = 32
TRAIN_EVERY = 4
TRACK_SEED = 0


def load() -> dict[str, float]:
    one, five, fifteen = os.getloadavg()
    return {"1min": one, "5min": five, "15min": fifteen}


def config(args: argparse.Namespace, total_steps: int) -> TrainConfig:
    return load_config("dqn", {
        "env.track_seeds": TRACK_SEED, "env.eval_track_seeds": TRACK_SEED,
        # SB3 trains once more than `learning_starts` steps are done: the first update of
        # both sides then comes at the same step
        "total_steps": total_steps, "start_training_at": args.learning_starts + 1,
        "training_interval": TRAIN_EVERY, "replay_memory.memory_size": args.buffer,
        "replay_memory.sample_size": BATCH, "target_update_interval": 1000,
        "evaluation_samples": 0, "eval_interval": 0, "snapshot_interval": 10**9,
        "strategy.epsilon": 1.0, "strategy.min_epsilon": 0.05,
        "strategy.epsilon_decay": 0.95 / args.explore_steps, "seed": 0,
        "optimizer.learning_rate": 1e-4, "loss": "huber", "clip_grad_norm": 10.0,
        "discount_factor": 0.99, "network.precision": args.precision,
    })


class Timed:
    """Wraps a callable and keeps the wall time of every call made while `on`."""

    def __init__(self, fn: Callable) -> None:
        self.fn, self.times, self.on = fn, [], False

    def __call__(self, *a, **kw):
        if not self.on:
            return self.fn(*a, **kw)
        t = time.perf_counter()
        out = self.fn(*a, **kw)
        self.times.append(time.perf_counter() - t)
        return out


def ms(times: list[float]) -> dict[str, float]:
    return {"mean_ms": 1e3 * statistics.fmean(times), "median_ms": 1e3 * statistics.median(times),
            "calls": len(times)}


BUCKETS = {  # (file suffix, function name): where the time goes
    "env.step (sim physics + render)": [("envs/race.py", "step")],
    "agent.act (greedy forward, batch 1)": [("agents/dqn.py", "act")],
    "replay.add": [("agents/replay.py", "add")],
    "replay.sample": [("agents/replay.py", "sample")],
    "agent.update (all of it)": [("agents/dqn.py", "update")],
    "  backward": [("torch/_tensor.py", "backward")],
    "  optimizer step": [("torch/optim/adam.py", "step")],
    "  clip_grad_norm_": [("nn/utils/clip_grad.py", "clip_grad_norm_")],
    "  batch_tensors (numpy -> torch)": [("agents/base.py", "batch_tensors")],
    "QNetwork.forward (update's two + act's)": [("models/networks.py", "forward")],
}

TOP_LEVEL = ("env.step (sim physics + render)", "agent.act (greedy forward, batch 1)",
             "replay.add", "replay.sample", "agent.update (all of it)")


def summarize_profile(profiler: cProfile.Profile, wall: float, top: int) -> dict[str, Any]:
    stats = pstats.Stats(profiler)
    total = stats.total_tt
    raw = stats.stats  # (file, line, name) -> (cc, nc, tt, ct, callers)
    buckets = {}
    for label, keys in BUCKETS.items():
        ct = sum(v[3] for (f, _, name), v in raw.items()
                 for suffix, fn in keys if f.endswith(suffix) and name == fn)
        buckets[label] = {"seconds": ct, "share": ct / total if total else 0.0}
    outer = sum(b["seconds"] for label, b in buckets.items() if label in TOP_LEVEL)
    buckets["everything else (loop, wrappers, logging)"] = {
        "seconds": total - outer, "share": (total - outer) / total if total else 0.0}
    rows = sorted(raw.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
    top_items = [{"function": f"{Path(f).name}:{line}({name})", "calls": v[1],
                  "tottime_s": v[2], "cumtime_s": v[3]} for (f, line, name), v in rows]
    return {"profiled_seconds": total, "wall_seconds_with_profiler": wall,
            "buckets": buckets, "top_by_tottime": top_items}
