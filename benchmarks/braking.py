"""How a continuous agent brakes: its controls against the expert's, where it leaves the road.

    python benchmarks/braking.py --checkpoint runs/td3/checkpoints/best [--track-seeds 1000-1019]

Drives the checkpoint's greedy policy from the grid of each track (as `pixeldrive eval` does)
and, beside it, asks the expert what it would do in the same state. Per track: how it ended,
the laps driven, the strongest brake the agent used, its steps braking harder than 0.1 against
the expert's in the same states (and how many of them with the throttle above half), its mean
throttle and brake (and the expert's mean throttle), and, where it left the road, the last
`--tail` steps (speed, the expert's target speed there, the agent's steer / accel / brake).
Writes JSON with every row (default `benchmarks/results/braking-<checkpoint name>.json`).

A TD3 run that stalls about a quarter of a lap into the held-out tracks shows here as an
actor whose brake never leaves sigmoid(−3) ≈ 0.05 (the saturation penalty's wall): it lifts
off the throttle into a hairpin at twice the expert's speed and runs wide.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pixeldrive.checkpoint import CheckpointError
from pixeldrive.envs.factory import make_env
from pixeldrive.episodes import run_episode
from pixeldrive.fileio import atomic_write_text
from pixeldrive.saved import load_agent
from pixeldrive.sim import Expert
from pixeldrive.sim.seeds import parse_seed_list

BRAKING = 0.1  # a brake above this counts as braking
THROTTLE_ON = 0.5  # braking with the throttle above this counts as braking on the throttle


def drive(env, agent, track_seed: int, tail: int) -> dict[str, Any]:
    race = env.unwrapped
    expert: list[Expert] = []  # made once the reset has chosen the track
    steps: list[dict[str, float]] = []

    def act(obs: np.ndarray) -> np.ndarray:
        sim = race.sim
        action = np.asarray(agent.act(obs, explore=False), dtype=np.float64)
        at = int(sim.s / sim.track.ds) % sim.track.n
        _, expert_accel, expert_brake = expert[0].act(sim)
        steps.append({"s": sim.s, "speed": sim.car.speed,
                      "target_speed": float(expert[0].profile[at]),
                      "steer": action[0], "accel": action[1], "brake": action[2],
                      "expert_accel": expert_accel, "expert_brake": expert_brake})
        return action.astype(np.float32)

    info = run_episode(env, act, seed=0, options={"track_seed": track_seed},
                       on_reset=lambda obs, info: expert.append(Expert(race.sim.track))).info
    brake = np.array([s["brake"] for s in steps])
    accel = np.array([s["accel"] for s in steps])
    return {"track_seed": track_seed, "termination": info.get("termination"),
            "laps": float(info.get("laps_done", 0.0)), "steps": len(steps),
            "max_brake": float(brake.max()), "braking_steps": int((brake > BRAKING).sum()),
            "expert_braking_steps": sum(s["expert_brake"] > BRAKING for s in steps),
            # the engine pushing against the brake: the car slows by the difference only
            "brake_on_throttle_steps": int(((brake > BRAKING) & (accel > THROTTLE_ON)).sum()),
            "mean_accel": float(accel.mean()), "mean_brake": float(brake.mean()),
            "expert_mean_accel": float(np.mean([s["expert_accel"] for s in steps])),
            "last_steps": [{k: round(float(v), 3) for k, v in s.items()} for s in steps[-tail:]]
            if info.get("termination") == "off_track" else []}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True, help="a DDPG/TD3 checkpoint (or run folder)")
    ap.add_argument("--track-seeds", default="1000-1019", help="tracks to drive, one lap each")
    ap.add_argument("--tail", type=int, default=12, help="steps shown before leaving the road")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--out", help="the JSON (default benchmarks/results/braking-NAME.json)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    try:
        cfg, agent, ckpt = load_agent(args.checkpoint)
        seeds = parse_seed_list(args.track_seeds)
    except (CheckpointError, ValueError) as exc:
        raise SystemExit(f"braking: {exc}") from None
    if agent.discrete:
        raise SystemExit(f"braking: {ckpt} is a {cfg.algorithm} agent; its brake is one of "
                         "env.discrete's levels, not a control this script reads (use ddpg/td3)")
    env = make_env(cfg.env, False, cfg.num_max_steps, evaluation=True)
    rows = []
    for seed in seeds:
        row = drive(env, agent, seed, args.tail)
        rows.append(row)
        print(f"{seed}: {str(row['termination']):9} {row['laps']:.2f} laps, {row['steps']} steps, "
              f"max brake {row['max_brake']:.2f}, braking {row['braking_steps']} steps "
              f"(the expert {row['expert_braking_steps']}), {row['brake_on_throttle_steps']} of "
              f"them on the throttle; mean accel {row['mean_accel']:.2f} (the expert "
              f"{row['expert_mean_accel']:.2f}), brake {row['mean_brake']:.2f}")
        for s in row["last_steps"]:
            print(f"    s {s['s']:7.1f} m  v {s['speed']:5.1f} m/s (expert's target "
                  f"{s['target_speed']:5.1f})  steer {s['steer']:5.2f} accel {s['accel']:4.2f} "
                  f"brake {s['brake']:4.2f} (expert {s['expert_brake']:4.2f})")
    lapped = [r["termination"] == "laps" for r in rows]
    summary = {"tracks": len(rows), "lapped": int(sum(lapped)),
               "max_brake": max(r["max_brake"] for r in rows),
               "braking_steps": sum(r["braking_steps"] for r in rows),
               "expert_braking_steps": sum(r["expert_braking_steps"] for r in rows),
               "brake_on_throttle_steps": sum(r["brake_on_throttle_steps"] for r in rows),
               "mean_accel": float(np.mean([r["mean_accel"] for r in rows])),
               "expert_mean_accel": float(np.mean([r["expert_mean_accel"] for r in rows])),
               "mean_brake": float(np.mean([r["mean_brake"] for r in rows]))}
    print(f"{summary['lapped']} of {summary['tracks']} lapped; max brake "
          f"{summary['max_brake']:.2f}; braking {summary['braking_steps']} steps, the expert "
          f"{summary['expert_braking_steps']} in the same states; {summary['brake_on_throttle_steps']} "
          f"steps braking on the throttle; mean accel {summary['mean_accel']:.2f} (the expert "
          f"{summary['expert_mean_accel']:.2f}), mean brake {summary['mean_brake']:.2f}")
    out = Path(args.out or f"benchmarks/results/braking-{ckpt.parent.parent.name}-{ckpt.name}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps({"benchmark": "braking", "checkpoint": str(ckpt),
                                       "command": " ".join(["python", "benchmarks/braking.py",
                                                            *(argv or sys.argv[1:])]),
                                       "summary": summary, "tracks": rows}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
