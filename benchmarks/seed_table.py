"""Table 1 of the seed paper rerun side by side: each row's published parameters
(configs/seeds/*.yaml) against our tuned ones (a `pixeldrive tune` best.yaml, where given) and
stable-baselines3's TD3 on the same env, over several seeds: episodes and env steps until the
mean of the last 100 returns reaches the goal, and the wall-clock, with the machine.

    python benchmarks/seed_table.py --rows lunar-d3qn,lunar-ddpg,sb3-td3 --seeds 0,1,2 \
        --max-minutes 10 --tuned lunar-ddpg=runs/tune-lunar-ddpg/best.yaml

A run that reaches its episode limit or `--max-minutes` first reports no convergence (null)
and the best 100-episode mean it got to. Writes JSON (default runs/seed-table/seed_table.json).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from host import host  # noqa: E402

from pixeldrive.config import TrainConfig, load_config  # noqa: E402
from pixeldrive.fileio import atomic_write_text  # noqa: E402

# the rows of Table 1 and the episodes the paper reports for each
PAPER = {"lunar-dqn": 158, "lunar-ddqn": 320, "lunar-d3qn": 107, "lunar-ddpg": 124,
         "bipedal-fork": 4109}
SB3_ENV, SB3_GOAL = "LunarLanderContinuous-v3", 200.0


class OutOfTime(Exception):
    """A run's wall-clock budget is spent."""


def run_ours(cfg: TrainConfig, run_dir: Path, max_s: float) -> dict[str, Any]:
    from pixeldrive.train import Trainer

    started = time.perf_counter()

    def progress(row: dict[str, Any]) -> None:
        if time.perf_counter() - started > max_s:
            raise OutOfTime

    trainer = Trainer(cfg, run_dir, progress=progress, report=False)
    try:
        result = trainer.train()
        stop = result["stop_reason"]
    except OutOfTime:
        stop = "max_minutes"
    c = trainer.counters
    return {"converged": c.converged, "stop": stop, "episodes": c.episodes, "steps": c.steps,
            "best_mean100": c.best_mean100 if np.isfinite(c.best_mean100) else None,
            "wall_s": time.perf_counter() - started}


def run_sb3_td3(seed: int, max_episodes: int, max_s: float) -> dict[str, Any]:
    """SB3's TD3 on the seed's env: 400-300 MLPs, lr 1e-3, γ 0.98, 200k replay, 10k random
    steps first, Gaussian action noise 0.1; stopped by the same rule through a callback."""
    import gymnasium as gym
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    env = gym.make(SB3_ENV)
    returns: list[float] = []
    state: dict[str, Any] = {"ep_return": 0.0, "converged": None, "best": None, "stop": None}
    started = time.perf_counter()

    class Rule(BaseCallback):
        def _on_step(self) -> bool:
            state["ep_return"] += float(self.locals["rewards"][0])
            if self.locals["dones"][0]:
                returns.append(state["ep_return"])
                state["ep_return"] = 0.0
                if len(returns) >= 100:
                    mean = float(np.mean(returns[-100:]))
                    state["best"] = mean if state["best"] is None else max(state["best"], mean)
                    if mean >= SB3_GOAL:
                        state["converged"] = {"episodes": len(returns),
                                              "steps": self.num_timesteps}
                        state["stop"] = "target_score"
                        return False
                if len(returns) >= max_episodes:
                    state["stop"] = "num_episodes"
                    return False
            if time.perf_counter() - started > max_s:
                state["stop"] = "max_minutes"
                return False
            return True

    n = env.action_space.shape[0]
    model = TD3("MlpPolicy", env, learning_rate=1e-3, buffer_size=200_000, learning_starts=10_000,
                gamma=0.98, action_noise=NormalActionNoise(np.zeros(n), 0.1 * np.ones(n)),
                policy_kwargs={"net_arch": [400, 300]}, seed=seed, device="cpu", verbose=0)
    model.learn(total_timesteps=10_000_000, callback=Rule())
    return {"converged": state["converged"], "stop": state["stop"], "episodes": len(returns),
            "steps": int(model.num_timesteps), "best_mean100": state["best"],
            "wall_s": time.perf_counter() - started}


def summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    done = [r["converged"] for r in runs if r["converged"]]
    return {"converged": f"{len(done)}/{len(runs)}",
            "episodes_mean": float(np.mean([d["episodes"] for d in done])) if done else None,
            "steps_mean": float(np.mean([d["steps"] for d in done])) if done else None,
            "wall_s_mean": float(np.mean([r["wall_s"] for r in runs]))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", default="lunar-dqn,lunar-ddqn,lunar-d3qn,lunar-ddpg,sb3-td3",
                    help=f"comma-separated: {', '.join(PAPER)}, sb3-td3")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--tuned", action="append", default=[], metavar="ROW=BEST_YAML",
                    help="our tuned config for a row (pixeldrive tune's best.yaml)")
    ap.add_argument("--max-episodes", type=int, default=None,
                    help="episode limit per run (default: each preset's, 800 for sb3-td3)")
    ap.add_argument("--max-minutes", type=float, default=10.0, help="wall-clock limit per run")
    ap.add_argument("--out", type=Path, default=ROOT / "runs/seed-table/seed_table.json")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    tuned = dict(item.split("=", 1) for item in args.tuned)
    rows = [r for r in args.rows.split(",") if r]
    unknown = [r for r in rows + list(tuned) if r not in PAPER and r != "sb3-td3"]
    if unknown:
        ap.error(f"unknown rows {unknown}; known: {', '.join(PAPER)}, sb3-td3")
    max_s = args.max_minutes * 60
    results: dict[str, Any] = {"benchmark": "seed_table", "host": host(), "seeds": seeds,
                               "max_minutes": args.max_minutes, "entries": []}
    base = args.out.parent / "runs"
    for row in rows:
        variants = [("sb3", None)] if row == "sb3-td3" else \
            [("seed", f"seeds/{row}")] + ([("tuned", tuned[row])] if row in tuned else [])
        for variant, config in variants:
            runs = []
            for seed in seeds:
                if config is None:
                    r = run_sb3_td3(seed, args.max_episodes or 800, max_s)
                else:
                    overrides: dict[str, Any] = {"seed": seed, "tensorboard": False}
                    if args.max_episodes:
                        overrides["num_episodes"] = args.max_episodes
                    cfg = load_config(config, overrides)
                    run_dir = base / f"{row}-{variant}-{seed}-{time.strftime('%H%M%S')}"
                    r = run_ours(cfg, run_dir, max_s)
                runs.append({"seed": seed, **r})
                conv = r["converged"] or {}
                print(f"{row:13s} {variant:5s} seed {seed}: episodes {conv.get('episodes', '—')}"
                      f"  steps {conv.get('steps', '—')}  ({r['stop']}, {r['episodes']} episodes,"
                      f" best mean100 {r['best_mean100']}, {r['wall_s']:.0f} s)", flush=True)
            entry = {"row": row, "variant": variant, "config": config,
                     "paper_episodes": PAPER.get(row), "runs": runs, **summary(runs)}
            results["entries"].append(entry)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(args.out, json.dumps(results, indent=2) + "\n")
    print(f"\n{'row':13s} {'variant':7s} {'paper':>6s} {'converged':>9s} {'episodes':>9s} "
          f"{'steps':>9s} {'wall s':>7s}")
    for e in results["entries"]:
        def fmt(v):
            return "—" if v is None else f"{v:.0f}"
        print(f"{e['row']:13s} {e['variant']:7s} {fmt(e['paper_episodes']):>6s} "
              f"{e['converged']:>9s} {fmt(e['episodes_mean']):>9s} {fmt(e['steps_mean']):>9s} "
              f"{e['wall_s_mean']:7.0f}")
    print(f"wrote {args.out} ({results['host']['cpu_model']}, {results['host']['cpus']} CPUs)")


if __name__ == "__main__":
    main()
