"""A shipped agent evaluated twice on the same held-out tracks: as `pixeldrive eval` runs it
(torch) and as its ONNX export runs in onnxruntime (`pixeldrive.export.onnx_policy`), so the
export is shown to drive as well, not only to agree frame by frame.

    python benchmarks/onnx_eval.py [--agent pretrained] [--track-seeds 1000-1019]
        [--threads 1] [--out benchmarks/results/onnx_eval.json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import torch
from host import host

from pixeldrive.envs.factory import make_env
from pixeldrive.evaluate import evaluate
from pixeldrive.export import export_model, onnx_policy
from pixeldrive.fileio import atomic_write_text
from pixeldrive.saved import load_agent
from pixeldrive.sim.seeds import parse_seed_list

KEEP = ("episodes", "lap_completion_rate", "mean_progress", "mean_speed", "speed_vs_expert",
        "off_track_rate", "mean_return")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agent", default="pretrained")
    p.add_argument("--track-seeds", default="1000-1019")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", type=Path)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    cfg, agent, _ = load_agent(args.agent)
    seeds = parse_seed_list(args.track_seeds)
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps, evaluation=True, track_seeds=seeds)
    result: dict = {"agent": args.agent, "track_seeds": args.track_seeds,
                    "threads": args.threads, "host": host()}
    with tempfile.TemporaryDirectory() as tmp:
        export_model(args.agent, tmp, "onnx")
        for runtime, act in (("torch", agent.greedy()),
                             ("onnxruntime", onnx_policy(tmp, args.threads))):
            start = time.perf_counter()
            r = evaluate(env, act, len(seeds), seeds, difficulty=cfg.env.difficulty,
                         action_repeat=cfg.env.action_repeat)
            result[runtime] = {**{k: r[k] for k in KEEP},
                               "seconds": round(time.perf_counter() - start, 1),
                               "lapped": [row["track_seed"] for row in r["per_episode"]
                                          if row["lap_completed"]],
                               "steps": [row["steps"] for row in r["per_episode"]]}
            print(runtime, json.dumps(result[runtime]), flush=True)
    env.close()
    if args.out:
        atomic_write_text(args.out, json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
