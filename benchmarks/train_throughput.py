"""Env steps per second while training DQN on pixeldrive/Race-v0: pixeldrive's `Trainer`
against stable-baselines3's `DQN("CnnPolicy")`, one after the other in one run, with the
compute floor of the network and a profile of where the rest of our time goes.

Both sides train the same network: the 4x128x128 Mnih encoder of `models.MnihEncoder`
(conv 32@16x16/4, 64@7x7/2, 64@3x3/1, linear 6400->512, ReLUs) and a linear head to the
1053 discrete controls. SB3's own `NatureCNN` is 8x8/4, 4x4/2, 3x3/1 and would do less
work, so SB3 gets a `features_extractor_class` that *is* our `MnihEncoder` (with SB3's image
normalisation turned off, since the encoder divides by 255 itself), and `net_arch=[]`, so its
Q head is the same single linear layer. Everything else is matched as far as SB3 allows:

* the same env: `RaceEnv` with the same arguments, wrapped in `Discretize1053` for SB3 and
  in the identical 13x9x9 `DiscretizeControls` by pixeldrive's `make_env`;
* replay of `--buffer` transitions, batch 32, one gradient step every 4 env steps after
  `--learning-starts` steps, Adam at 1e-4, Huber loss, gradient norm clipped at 10,
  gamma 0.99, plain (not double) DQN;
* epsilon from 1.0 to 0.05, linear over the first `--explore-steps` env steps (SB3's
  `exploration_fraction` is set so the two schedules coincide); random actions need no
  forward pass on either side;
* target network: ours copies every 1000 updates, SB3 every 4000 env steps: the same
  period, and neither copies within the default run;
* the same torch thread count (`--threads`, process-wide).

Differences that remain: SB3 stores obs and next_obs whole (pixeldrive stores each frame
once and rebuilds stacks when sampling), wraps the env in `Monitor` and `DummyVecEnv`, and
its replay batches are float-cast by its preprocessing instead of inside the encoder.

Figures, for the `--steps` env steps after the learning start (the warm-up is not timed):

* env steps/s of each side;
* time per update: ours is `ReplayMemory.sample` + `DQNAgent.update` (the update includes
  the batch's numpy->torch conversion), SB3's is one `DQN.train` call (its sampling
  included);
* the compute floor: forward + backward + Adam step of the same network on a ready batch
  of 32 (and, as a second floor, the same plus the target network's no-grad forward on the
  next observations, which every DQN update needs);
* paired update calls: after the runs, one update of each side (on its own filled replay)
  and one floor step, interleaved for `--paired-repeats` rounds; their ratios are medians of
  per-round ratios, so a change in machine load cancels out. On a shared machine this is the
  figure to trust for time per update: whole runs minutes apart see different loads;
* a cProfile of our loop over `--profile-steps` steps after a learning start, in a run of
  its own (profiling slows Python code, so it is never the timed run).

    python benchmarks/train_throughput.py [--steps 2000] [--learning-starts 500] [--rounds 1]
        [--paired-repeats 15] [--profile-steps 400] [--threads 1] [--out PATH]

stable-baselines3 comes with the ``peers`` extra: ``pip install -e ".[peers]"``.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import stable_baselines3
import torch
from host import host
from pixeldrive.models import build_q_network
from train_throughput_common import BATCH, TRAIN_EVERY, Timed, config, load, ms, summarize_profile
from train_throughput_sb3 import run_sb3

from pixeldrive.agents.base import make_optimizer, resolve_precision
from pixeldrive.config_sections import OptimizerConfig
from pixeldrive.train import Trainer

TARGET_UPDATE_VS_FLOOR = 1.2
TARGET_STEPS_VS_SB3 = 1.3
# -- the compute floor --------------------------------------------------------------------

def floor_steps(precision: str, plain: bool = False) -> tuple[Callable[[], None],
                                                               Callable[[], None]]:
    """(forward+backward+step, the same plus the target's forward) on a ready batch of 32,
    for the network ours trains (at `precision`, with our optimizer) or, with `plain`, the
    float32 network with torch's default Adam: the floor as the issue states it."""
    torch.manual_seed(0)
    p = "fp32" if plain else resolve_precision(precision, "cpu")
    net = build_q_network((4, 128, 128), 1053, precision=p)
    target = build_q_network((4, 128, 128), 1053, precision=p).requires_grad_(False)
    opt = (torch.optim.Adam(net.parameters(), lr=1e-4) if plain
           else make_optimizer(net.parameters(), OptimizerConfig(learning_rate=1e-4)))
    obs = torch.randint(0, 256, (BATCH, 4, 128, 128), dtype=torch.uint8)
    next_obs = torch.randint(0, 256, (BATCH, 4, 128, 128), dtype=torch.uint8)

    def train_step() -> None:
        opt.zero_grad(set_to_none=True)
        net(obs).mean().backward()
        opt.step()

    def with_target() -> None:
        with torch.no_grad():
            target(next_obs)
        train_step()

    return train_step, with_target


def floor(repeats: int, precision: str, plain: bool = False) -> dict[str, Any]:
    train_step, dqn_step = floor_steps(precision, plain)
    out = {}
    for name, step in (("forward_backward_adam", train_step),
                       ("plus_target_forward", dqn_step)):
        for _ in range(3):
            step()
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            step()
            times.append(time.perf_counter() - t)
        out[name] = ms(times)
    return out


# -- pixeldrive ---------------------------------------------------------------------------

def run_ours(args: argparse.Namespace, steps: int, profile: bool = False,
             keep: dict[str, Any] | None = None) -> dict[str, Any]:
    total = args.learning_starts + steps
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(config(args, total), Path(tmp) / "run")
        agent, replay = trainer.agent, trainer.replay
        update, sample = Timed(agent.update), Timed(replay.sample)
        agent.update, replay.sample = update, sample
        marks: dict[int, float] = {}
        profiler = cProfile.Profile() if profile else None
        observe = agent.observe_step

        def observe_step(ended: bool) -> None:
            observe(ended)
            n = trainer.counters.steps
            if n == args.learning_starts:
                marks[n] = time.perf_counter()
                update.on = sample.on = True
                if profiler:
                    profiler.enable()
            elif n == total:
                if profiler:
                    profiler.disable()
                marks[n] = time.perf_counter()
                update.on = sample.on = False

        agent.observe_step = observe_step
        result = trainer.train()
        if keep is not None:
            keep["pixeldrive"] = lambda: agent.update(replay.sample(BATCH))
    assert result["steps"] == total, result
    wall = marks[total] - marks[args.learning_starts]
    out: dict[str, Any] = {
        "env_steps": steps, "seconds": wall, "steps_per_s": steps / wall,
        "updates": len(update.times), "update": ms(update.times), "sample": ms(sample.times),
        "update_plus_sample_mean_ms": 1e3 * (statistics.fmean(update.times)
                                             + statistics.fmean(sample.times)),
        "episodes": result["episodes"],
    }
    if profiler:
        out["profile"] = summarize_profile(profiler, wall, args.top)
    return out


def paired(keep: dict[str, Callable[[], Any]], repeats: int, precision: str) -> dict[str, Any]:
    """One update of each side and one floor step, interleaved, `repeats` times (the order
    rotating): a change in machine load then falls on all of them alike, and the ratios are
    medians of ratios within a round."""
    train_step, with_target = floor_steps(precision)
    fns = {"pixeldrive": keep["pixeldrive"], "sb3": keep["sb3"], "floor": train_step,
           "floor_plus_target": with_target}
    names = list(fns)
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {n: [] for n in names}
    for i in range(repeats):
        for name in names[i % len(names):] + names[:i % len(names)]:
            t = time.perf_counter()
            fns[name]()
            times[name].append(time.perf_counter() - t)

    def ratio(a: str, b: str) -> float:
        return statistics.median(x / y for x, y in zip(times[a], times[b], strict=True))

    out: dict[str, Any] = {n: ms(t) for n, t in times.items()}
    out["ratios"] = {
        "ours_update_vs_forward_backward_adam": ratio("pixeldrive", "floor"),
        "ours_update_vs_plus_target_forward": ratio("pixeldrive", "floor_plus_target"),
        "sb3_train_vs_plus_target_forward": ratio("sb3", "floor_plus_target"),
        "ours_update_vs_sb3_train": ratio("pixeldrive", "sb3"),
    }
    return out


# -- main ---------------------------------------------------------------------------------

def combine(runs: list[dict[str, Any]], key: str) -> dict[str, Any]:
    """Runs of one side pooled: env steps over seconds, and the mean time per update call."""
    steps = sum(r["env_steps"] for r in runs)
    seconds = sum(r["seconds"] for r in runs)
    calls = sum(r[key]["calls"] for r in runs)
    mean = sum(r[key]["mean_ms"] * r[key]["calls"] for r in runs) / calls
    return {"env_steps": steps, "seconds": seconds, "steps_per_s": steps / seconds,
            "updates": calls, f"{key}_mean_ms": mean, "runs": runs}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=2000, help="timed env steps per side and round")
    ap.add_argument("--learning-starts", type=int, default=500)
    ap.add_argument("--rounds", type=int, default=1,
                    help="rounds of one run per side; the order alternates (ours, SB3, SB3, "
                    "ours, ...) so that a change in machine load falls on both sides")
    ap.add_argument("--explore-steps", type=int, default=1000,
                    help="env steps over which epsilon falls from 1.0 to 0.05")
    ap.add_argument("--buffer", type=int, default=5000, help="replay capacity, both sides")
    ap.add_argument("--profile-steps", type=int, default=400,
                    help="env steps profiled after a learning start (0: no profile)")
    ap.add_argument("--floor-repeats", type=int, default=10,
                    help="timed steps per floor measurement (one before every run, one at the "
                    "end)")
    ap.add_argument("--paired-repeats", type=int, default=15,
                    help="rounds of interleaved single update calls of both sides and the "
                    "floor, after the runs (0: none)")
    ap.add_argument("--threads", type=int, default=1,
                    help="torch CPU threads for everything (0: torch's default)")
    ap.add_argument("--top", type=int, default=15, help="profile rows to print")
    ap.add_argument("--precision", default="auto", choices=("auto", "fp32", "bf16"),
                    help="our encoder's precision (network.precision); SB3 trains float32")
    ap.add_argument("--out", default="benchmarks/results/train_throughput.json")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)

    results: dict[str, Any] = {
        "benchmark": "train_throughput",
        "machine": host() | {"stable_baselines3": stable_baselines3.__version__},
        "load_average_before": load(),
        "config": {"env": "pixeldrive/Race-v0, 4x128x128 gray, track seed 0, Discretize1053",
                   "network": "MnihEncoder(4, 128, width 1, 512 features) + Linear(512, 1053)",
                   "batch": BATCH, "precision": resolve_precision(args.precision, "cpu"), "train_every": TRAIN_EVERY, "buffer": args.buffer,
                   "learning_starts": args.learning_starts, "timed_steps": args.steps,
                   "rounds": args.rounds, "explore_steps": args.explore_steps,
                   "profile_steps": args.profile_steps},
    }
    print(f"load average {results['load_average_before']}, torch threads "
          f"{torch.get_num_threads()}")

    floors: list[dict[str, Any]] = []

    def measure_floor() -> None:
        floors.append(floor(args.floor_repeats, args.precision))
        f = floors[-1]
        print(f"  floor: forward+backward+Adam {f['forward_backward_adam']['median_ms']:.1f} ms,"
              f" plus target forward {f['plus_target_forward']['median_ms']:.1f} ms (batch 32)")

    runs: dict[str, list[dict[str, Any]]] = {"pixeldrive": [], "sb3": []}
    keep: dict[str, Callable[[], Any]] = {}
    for r in range(args.rounds):
        order = ("pixeldrive", "sb3") if r % 2 == 0 else ("sb3", "pixeldrive")
        for side in order:
            measure_floor()
            if side == "pixeldrive":
                run = run_ours(args, args.steps, keep=keep)
                print(f"round {r + 1} pixeldrive Trainer: {run['steps_per_s']:.2f} env steps/s,"
                      f" {run['updates']} updates, update {run['update']['mean_ms']:.1f} ms + "
                      f"sample {run['sample']['mean_ms']:.2f} ms")
            else:
                run = run_sb3(args, args.steps, keep=keep)
                print(f"round {r + 1} SB3 DQN:            {run['steps_per_s']:.2f} env steps/s,"
                      f" {run['updates']} updates, train() {run['train_call']['mean_ms']:.1f} ms")
            run["load_average_after"] = load()
            runs[side].append(run)
    measure_floor()

    for run in runs["pixeldrive"]:
        run["update_and_sample"] = {"mean_ms": run["update_plus_sample_mean_ms"],
                                    "calls": run["updates"]}
    ours = results["pixeldrive"] = combine(runs["pixeldrive"], "update_and_sample")
    sb3 = results["sb3"] = combine(runs["sb3"], "train_call")
    fb = statistics.fmean(f["forward_backward_adam"]["mean_ms"] for f in floors)
    fbt = statistics.fmean(f["plus_target_forward"]["mean_ms"] for f in floors)
    plain = floor(args.floor_repeats, "fp32", plain=True)
    results["floor"] = {"precision": resolve_precision(args.precision, "cpu"),
                        "forward_backward_adam_mean_ms": fb, "plus_target_forward_mean_ms": fbt,
                        "measurements": floors, "fp32_plain_adam": plain}
    print(f"  float32 floor with torch's default Adam: "
          f"{plain['forward_backward_adam']['median_ms']:.1f} ms "
          f"(+ target forward {plain['plus_target_forward']['median_ms']:.1f} ms)")
    per_update = ours["update_and_sample_mean_ms"]
    ratios = {
        "ours_update_vs_forward_backward_adam": per_update / fb,
        "ours_update_vs_plus_target_forward": per_update / fbt,
        "sb3_train_vs_plus_target_forward": sb3["train_call_mean_ms"] / fbt,
        "ours_update_vs_sb3_train": per_update / sb3["train_call_mean_ms"],
        "ours_steps_per_s_vs_sb3": ours["steps_per_s"] / sb3["steps_per_s"],
    }
    results["ratios"] = ratios
    results["targets"] = {
        "update_vs_floor": TARGET_UPDATE_VS_FLOOR, "steps_per_s_vs_sb3": TARGET_STEPS_VS_SB3,
        "update_vs_floor_met": ratios["ours_update_vs_forward_backward_adam"]
        <= TARGET_UPDATE_VS_FLOOR,
        "steps_per_s_vs_sb3_met": ratios["ours_steps_per_s_vs_sb3"] >= TARGET_STEPS_VS_SB3,
    }
    print(f"pixeldrive: {ours['steps_per_s']:.2f} env steps/s, {per_update:.1f} ms per update "
          f"(sample + update); SB3: {sb3['steps_per_s']:.2f} env steps/s, "
          f"{sb3['train_call_mean_ms']:.1f} ms per train(); floor {fb:.1f} ms "
          f"(+ target forward {fbt:.1f} ms)")
    for k, v in ratios.items():
        print(f"  {k:40s} {v:6.3f}")

    if args.paired_repeats:
        results["paired"] = pr = paired(keep, args.paired_repeats, args.precision)
        results["targets"]["paired_update_vs_floor_met"] = \
            pr["ratios"]["ours_update_vs_forward_backward_adam"] <= TARGET_UPDATE_VS_FLOOR
        print(f"paired, interleaved update calls ({args.paired_repeats} rounds), medians: ours "
              f"{pr['pixeldrive']['median_ms']:.1f} ms, SB3 train() {pr['sb3']['median_ms']:.1f} ms, "
              f"floor {pr['floor']['median_ms']:.1f} ms (+ target forward "
              f"{pr['floor_plus_target']['median_ms']:.1f} ms)")
        for k, v in pr["ratios"].items():
            print(f"  {k:40s} {v:6.3f}")

    if args.profile_steps:
        prof = run_ours(args, args.profile_steps, profile=True)["profile"]
        results["profile"] = prof
        print(f"profile of our loop over {args.profile_steps} steps after the learning start "
              f"({prof['profiled_seconds']:.1f} s profiled):")
        for label, b in prof["buckets"].items():
            print(f"  {label:40s} {b['seconds']:7.2f} s  {100 * b['share']:5.1f} %")
        print("  top functions by own time:")
        for row in prof["top_by_tottime"]:
            print(f"    {row['tottime_s']:7.2f} s  {row['calls']:7d} calls  {row['function']}")

    results["load_average_after"] = load()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
