"""Learning from demonstrations against learning from scratch, same agent, same budget.

Records `--demo-episodes` expert episodes on the training tracks, then trains the same preset
twice — from scratch, and with `demonstrations:` (pretraining on them, and the replay seeded
with them) — and evaluates both without exploration on held-out tracks every
`--eval-interval` env steps. Prints both curves; the demonstrated transitions are reported
beside the env steps so a budget comparison can count them.

    python benchmarks/demo_learning.py [--config td3] [--steps 15000] [--demo-episodes 10]
        [--pretrain-updates 1000] [--difficulty easy]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from pixeldrive.config import load_config, parse_seed_list
from pixeldrive.data import record, sim_controller, writer_for_env
from pixeldrive.envs import RaceEnv
from pixeldrive.report import eval_curve
from pixeldrive.train import Trainer


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="td3")
    ap.add_argument("--steps", type=int, default=15_000)
    ap.add_argument("--demo-episodes", type=int, default=10)
    ap.add_argument("--pretrain-updates", type=int, default=1000)
    ap.add_argument("--difficulty", default="easy")
    ap.add_argument("--train-tracks", default="0-9")
    ap.add_argument("--eval-tracks", default="1000-1004")
    ap.add_argument("--eval-interval", type=int, default=5000)
    ap.add_argument("--eval-episodes", type=int, default=5)
    ap.add_argument("--keep", help="keep the dataset and run folders here")
    ap.add_argument("--out", default="benchmarks/results/demo_learning.json")
    args = ap.parse_args()
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="pd-demos-"))
    root.mkdir(parents=True, exist_ok=True)

    demos = root / "expert"
    env = RaceEnv(track_seed=parse_seed_list(args.train_tracks), difficulty=args.difficulty,
                  start="random", max_steps=1500)
    t = time.perf_counter()
    summaries = record(env, sim_controller("expert", env, 0), args.demo_episodes,
                       writer_for_env(demos, env, source="sim", force=True), seed=0)
    demo_steps = sum(s.steps for s in summaries)
    print(f"recorded {args.demo_episodes} expert episodes, {demo_steps} steps, "
          f"{time.perf_counter() - t:.0f} s")

    common = {"total_steps": args.steps, "env.difficulty": args.difficulty,
              "env.track_seeds": args.train_tracks, "env.eval_track_seeds": args.eval_tracks,
              "eval_interval": args.eval_interval, "evaluation_samples": args.eval_episodes}
    runs = {}
    for name, extra in (("scratch", {}), ("demonstrations", {"demonstrations": {
            "dataset": str(demos), "pretrain_updates": args.pretrain_updates}})):
        t = time.perf_counter()
        run_dir = root / name
        if run_dir.exists():
            shutil.rmtree(run_dir)
        Trainer(load_config(args.config, {**common, **extra}), run_dir).train()
        runs[name] = {"wall_s": time.perf_counter() - t, "curve": eval_curve(run_dir)}
        if name == "demonstrations":
            runs[name]["demonstrations"] = json.loads(
                (run_dir / "demonstrations.json").read_text())
        print(f"{name}: {runs[name]['wall_s'] / 60:.1f} min")
        for c in runs[name]["curve"]:
            print(f"   {c['steps']:>7} env steps: progress {c['mean_progress']:.3f} laps, "
                  f"laps completed {c['lap_completion_rate']:.0%}")

    final = runs["scratch"]["curve"][-1]["mean_progress"]
    reached = next((c["steps"] for c in runs["demonstrations"]["curve"]
                    if c["mean_progress"] >= final), None)
    print(f"scratch reaches {final:.3f} laps at {args.steps} env steps; with {demo_steps} "
          f"demonstrated steps the pretrained agent reaches it at "
          f"{reached if reached is not None else 'no evaluation within the budget'} env steps")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"config": args.config, "steps": args.steps,
                               "demo_steps": demo_steps, "difficulty": args.difficulty,
                               "runs": runs, "scratch_final_progress": final,
                               "demonstrations_reach_it_at": reached}, indent=1))
    print(f"wrote {out}")
    if not args.keep:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
