"""Env steps per second: pixeldrive/Race-v0 against gymnasium's CarRacing-v3, in one run.

Random actions; resets are excluded from the step timing and reported separately. Also
measures `gymnasium.vector.AsyncVectorEnv` with 2 workers of Race-v0.

    python benchmarks/sim_throughput.py [--steps 20000] [--peer-steps 1500] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from host import host

import pixeldrive  # noqa: F401  (registers pixeldrive/Race-v0)


def time_env(env: gym.Env, steps: int, seed: int = 0) -> dict:
    """Steps/s with resets timed apart from steps."""
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    t = time.perf_counter()
    env.reset(seed=seed)
    reset_times = [time.perf_counter() - t]
    step_time = 0.0
    for _ in range(steps):
        a = rng.uniform(low, high).astype(np.float32)
        t = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        step_time += time.perf_counter() - t
        if term or trunc:
            t = time.perf_counter()
            env.reset()
            reset_times.append(time.perf_counter() - t)
    return {"steps": steps, "steps_per_s": steps / step_time, "resets": len(reset_times),
            "mean_reset_ms": 1e3 * float(np.mean(reset_times)),
            "first_reset_ms": 1e3 * reset_times[0]}


def time_vector(steps: int, workers: int = 2) -> dict:
    envs = gym.vector.AsyncVectorEnv(
        [lambda: gym.make("pixeldrive/Race-v0") for _ in range(workers)])
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    low, high = envs.single_action_space.low, envs.single_action_space.high
    for _ in range(20):  # warm-up: workers build their track textures
        envs.step(rng.uniform(low, high, (workers, 3)).astype(np.float32))
    t = time.perf_counter()
    n = steps // workers
    for _ in range(n):
        envs.step(rng.uniform(low, high, (workers, 3)).astype(np.float32))
    dt = time.perf_counter() - t
    envs.close()
    return {"workers": workers, "env_steps": n * workers, "steps_per_s": n * workers / dt,
            "note": "autoreset included (gymnasium's next-step autoreset)"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20_000, help="Race-v0 steps")
    ap.add_argument("--peer-steps", type=int, default=1_500, help="CarRacing-v3 steps")
    ap.add_argument("--out", default="benchmarks/results/sim_throughput.json")
    args = ap.parse_args()

    results: dict = {"machine": host()}
    race = gym.make("pixeldrive/Race-v0")
    race.reset(seed=0)  # the first reset paints the texture: counted in first_reset_ms below
    results["race_v0"] = time_env(race, args.steps)
    print(f"pixeldrive/Race-v0 (4x128x128 gray): {results['race_v0']['steps_per_s']:8.0f} "
          f"steps/s, mean reset {results['race_v0']['mean_reset_ms']:.2f} ms")
    cold = time.perf_counter()
    gym.make("pixeldrive/Race-v0", track_seed=987_654).reset(seed=0)
    results["race_v0"]["new_track_reset_ms"] = 1e3 * (time.perf_counter() - cold)
    print(f"  reset onto a track not seen before (generate + paint): "
          f"{results['race_v0']['new_track_reset_ms']:.0f} ms")

    try:
        peer = gym.make("CarRacing-v3")
    except Exception as exc:  # box2d is an optional extra
        results["carracing_v3"] = {"error": f"{type(exc).__name__}: {exc}",
                                   "fix": "pip install 'pixeldrive[peers]'"}
        print(f"CarRacing-v3 unavailable: {exc}  (pip install 'pixeldrive[peers]')")
    else:
        results["carracing_v3"] = time_env(peer, args.peer_steps)
        ratio = results["race_v0"]["steps_per_s"] / results["carracing_v3"]["steps_per_s"]
        results["ratio_race_over_carracing"] = ratio
        print(f"CarRacing-v3 (96x96 RGB):            "
              f"{results['carracing_v3']['steps_per_s']:8.0f} steps/s, mean reset "
              f"{results['carracing_v3']['mean_reset_ms']:.1f} ms")
        print(f"ratio Race-v0 / CarRacing-v3: {ratio:.1f}x")

    results["race_v0_async_2"] = time_vector(args.steps // 2)
    print(f"AsyncVectorEnv(2 x Race-v0):         "
          f"{results['race_v0_async_2']['steps_per_s']:8.0f} env steps/s")

    results["targets"] = {"steps_per_s": 5000, "ratio_over_carracing": 40}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
