"""Env steps/s and updates/s of the one-process trainer against `--workers 1` and `--workers 2`
(env actors on a local Ray, the learner in this process), side by side in one run, at the
same update-to-data ratio, with what crosses the wire: bytes per transition sent and the
weight-publish latency.

Every side trains the same config: the default preset (D3QN, 4×128² pixel stacks, the sim)
for `--steps` env steps, updates every `training_interval` (4) steps from `--learning-starts`
on, no evaluations, no TensorBoard, torch on `--threads` threads in the learner (and one in
each actor). Rates come from the trainer's progress ticks (every 250 env steps): the acting
phase (before the first update; what the actors and the learner's intake can do) and the
learning phase (the tick at the first update to the last), so neither Ray's start nor the
actors' imports are timed. The learner's own time per publish (`ray.put` of the policy's
weights and a reference sent to each actor) and the time until an actor has them in place
(it takes them between two segments, so this includes the rest of the segment under way)
come from the pool.

    nice -n 19 flock /tmp/torcs.lock python benchmarks/scale.py [--steps 3000]
        [--learning-starts 1000] [--workers 1,2] [--threads 1] [--out PATH]

Needs the distributed extra: pip install -e ".[distributed]".
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

from host import host

from pixeldrive.config import load_config
from pixeldrive.train import Trainer

TICK = 250  # env steps between two progress ticks of the trainer


def config(args: argparse.Namespace, workers: int):
    return load_config("d3qn", {
        "total_steps": args.steps, "start_training_at": args.learning_starts,
        "evaluation_samples": 0, "eval_interval": 0, "tensorboard": False,
        "num_threads": args.threads, "replay_memory.memory_size": 20_000,
        "distributed.workers": workers, "distributed.publish_interval": args.publish_interval})


def rates(ticks: list[tuple[float, int, int]], learning_starts: int) -> dict[str, Any]:
    """Env steps/s and updates/s between ticks: before the first update, and after it."""
    def between(a: tuple[float, int, int], b: tuple[float, int, int]) -> dict[str, float]:
        dt = b[0] - a[0]
        return {"env_steps_per_s": (b[1] - a[1]) / dt, "updates_per_s": (b[2] - a[2]) / dt,
                "seconds": dt, "env_steps": b[1] - a[1]}
    acting = [t for t in ticks if t[1] <= learning_starts]
    learning = [t for t in ticks if t[1] >= learning_starts]
    return {"acting": between(acting[0], acting[-1]) if len(acting) > 1 else None,
            "learning": between(learning[0], learning[-1]) if len(learning) > 1 else None}


def run(args: argparse.Namespace, workers: int, root: Path) -> dict[str, Any]:
    ticks: list[tuple[float, int, int]] = []

    def progress(row: dict[str, Any]) -> None:
        if row["kind"] == "tick":
            ticks.append((time.perf_counter(), row["steps"], row["updates"]))

    cfg, run_dir = config(args, workers), root / f"workers-{workers}"
    started = time.perf_counter()
    if workers:
        from pixeldrive.distributed.learner import DistributedTrainer

        trainer: Trainer = DistributedTrainer(cfg, run_dir, progress=progress)
    else:
        trainer = Trainer(cfg, run_dir, progress=progress)
    result = trainer.train()
    out = {"workers": workers, "steps": result["steps"], "updates": result["updates"],
           "wall_s": time.perf_counter() - started,
           "updates_per_env_step": result["updates"] / max(result["steps"] - args.learning_starts
                                                           + 1, 1),
           **rates(ticks, args.learning_starts)}
    if workers:
        out["wire"] = trainer.throughput()
    line = out["learning"] or {}
    print(f"workers {workers}: learning {line.get('env_steps_per_s', 0):.0f} env steps/s, "
          f"{line.get('updates_per_s', 0):.1f} updates/s; acting "
          f"{(out['acting'] or {}).get('env_steps_per_s', 0):.0f} env steps/s"
          + (f"; {out['wire']['bytes_per_transition']:.0f} B/transition, publish "
             f"{(out['wire']['publish_latency_s_median'] or 0) * 1e3:.0f} ms to the actors"
             if workers else ""), flush=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--learning-starts", type=int, default=1000)
    parser.add_argument("--workers", default="1,2", help="worker counts besides one process")
    parser.add_argument("--publish-interval", type=int, default=50)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default="benchmarks/results/scale.json")
    args = parser.parse_args()
    if args.learning_starts % TICK or args.steps % TICK:
        parser.error(f"--steps and --learning-starts must be multiples of {TICK} (the ticks)")
    machine = host()
    sides = []
    with tempfile.TemporaryDirectory() as tmp:
        for workers in [0, *(int(w) for w in args.workers.split(","))]:
            sides.append(run(args, workers, Path(tmp)))
    result = {"benchmark": "scale", "host": machine, "config": {
        "preset": "d3qn", "steps": args.steps, "learning_starts": args.learning_starts,
        "training_interval": config(args, 0).training_interval,
        "publish_interval": args.publish_interval, "threads": args.threads,
        "segment_steps": config(args, 0).distributed.segment_steps},
        "runs": sides}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
