"""Learning from the estimated reward: the same agent trained on the sim's true reward and on
the reward `pixeldrive.reward` reads off the frames (the sim's reward hidden), scored alike.

Both runs evaluate without exploration on the same held-out tracks with the true metrics
(progress, lap completion); the figure that matters is the estimated-reward run's mean
progress against the true-reward run's at the same step budget (target: at least 80 %).

    python benchmarks/estimated_reward_learning.py [--config ddpg-state] [--steps 20000]
        [--difficulty easy] [--set KEY=VALUE ...] [--out benchmarks/results/estimated_reward_learning.json]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import yaml

from pixeldrive.config import load_config
from pixeldrive.fileio import atomic_write_text
from pixeldrive.report import eval_curve
from pixeldrive.train import Trainer


def run(preset: str, reward: str, args: argparse.Namespace, root: Path) -> dict:
    cfg = load_config(preset, {
        "total_steps": args.steps, "env.reward": reward, "env.difficulty": args.difficulty,
        "env.track_seeds": args.train_tracks, "env.eval_track_seeds": args.eval_tracks,
        "eval_interval": args.eval_interval, "evaluation_samples": args.eval_episodes,
        "seed": args.seed, "num_threads": 1, **args.overrides,
    })
    t = time.perf_counter()
    result = Trainer(cfg, root / f"{preset}-{reward}").train()
    curve = eval_curve(root / f"{preset}-{reward}")
    return {"reward": reward, "wall_s": time.perf_counter() - t, "steps": result["steps"],
            "episodes": result["episodes"], "curve": curve, "final": curve[-1] if curve else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="ddpg-state")
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--difficulty", default="easy")
    ap.add_argument("--train-tracks", default="0-9")
    ap.add_argument("--eval-tracks", default="1000-1004")
    ap.add_argument("--eval-interval", type=int, default=5_000)
    ap.add_argument("--eval-episodes", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override (YAML value), e.g. strategy.method=gaussian; repeatable")
    ap.add_argument("--keep", help="keep the run folders here")
    ap.add_argument("--out", default="benchmarks/results/estimated_reward_learning.json")
    args = ap.parse_args()
    if bad := [i for i in args.set if "=" not in i]:
        ap.error(f"--set expects KEY=VALUE, got {bad[0]!r}")
    args.overrides = {k.strip(): yaml.safe_load(v) for k, v in (i.split("=", 1) for i in args.set)}
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="pd-estrew-"))
    rows = [run(args.config, reward, args, root) for reward in ("torcs", "estimated")]
    for r in rows:
        print(f"reward={r['reward']:>9}: {r['wall_s'] / 60:5.1f} min, {r['episodes']} episodes")
        for c in r["curve"]:
            print(f"   {c['steps']:>7} steps: progress {c['mean_progress']:.3f} laps, "
                  f"laps completed {c['lap_completion_rate']:.0%}, speed/expert "
                  f"{c['speed_vs_expert']:.2f}")
    true_p, est_p = (r["final"]["mean_progress"] for r in rows)
    ratio = est_p / true_p if true_p else float("nan")
    print(f"estimated-reward progress / true-reward progress at {args.steps} steps: "
          f"{ratio:.2f} (target >= 0.80)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps({"config": args.config, "overrides": args.overrides,
                               "steps": args.steps,
                               "difficulty": args.difficulty, "train_tracks": args.train_tracks,
                               "eval_tracks": args.eval_tracks, "runs": rows,
                               "progress_ratio": ratio, "target": 0.8}, indent=1))
    print(f"wrote {out}")
    if not args.keep:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
