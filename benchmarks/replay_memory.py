"""Replay memory size and sampling speed: pixeldrive's ReplayMemory against stable-baselines3's
ReplayBuffer (plain, and with optimize_memory_usage=True), side by side in one run.

Observations are 4 stacked 128x128 uint8 frames, actions a Box(3) of float32, all three buffers
at the same capacity. Two memory figures per buffer, counted the same way for each:

* allocated: the sum of ``ndarray.nbytes`` over every array the buffer holds, divided by the
  capacity. numpy zero-fills lazily, so this is what the buffer will occupy once full, not what
  is resident right after construction.
* resident: the growth of the process's resident set while ``--fill`` transitions are added,
  divided by ``--fill``: what filling actually costs.

Then ``sample()`` is timed for batch 32 and 256 (SB3 returns torch tensors, so ours is timed
both as numpy and followed by ``Batch.to_torch()``).

    python benchmarks/replay_memory.py [--capacity 100000] [--fill 10000] [--out PATH]

stable-baselines3 comes with the ``peers`` extra: ``pip install -e ".[peers]"``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import time
from collections import deque
from collections.abc import Callable, Iterator
from pathlib import Path

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch
from host import host
from stable_baselines3.common.buffers import ReplayBuffer

from pixeldrive.agents.replay import ReplayMemory

OBS_SHAPE = (4, 128, 128)
TARGET_BYTES_PER_TRANSITION = 17 * 1024
TARGET_RATIO_VS_SB3_OPTIMIZED = 3.8


def resident_bytes() -> int | None:
    try:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        return None


def array_bytes(holder: object) -> int:
    """Bytes of every numpy array held as an attribute."""
    return sum(v.nbytes for v in vars(holder).values() if isinstance(v, np.ndarray))


def transitions(count: int, episode_length: int, seed: int) -> Iterator[tuple]:
    """Env-like transitions: frames stacked as the env does (reset repeats the first frame),
    episodes of random length ending terminated or truncated at random."""
    rng = np.random.default_rng(seed)
    # A pool of random frames stands in for rendering: content does not change memory use.
    pool = rng.integers(0, 256, (257, *OBS_SHAPE[1:]), dtype=np.uint8)
    frames: deque[np.ndarray] = deque(maxlen=OBS_SHAPE[0])
    remaining = 0
    obs = None
    for t in range(count):
        if remaining == 0:
            remaining = int(rng.integers(episode_length // 2, episode_length * 3 // 2 + 1))
            frames.extend([pool[t % len(pool)]] * OBS_SHAPE[0])
            obs = np.stack(frames)
            truncate = bool(rng.integers(2))
        frames.append(pool[(t * 7 + 1) % len(pool)])
        next_obs = np.stack(frames)
        remaining -= 1
        ends = remaining == 0
        action = rng.uniform([-1, 0, 0], [1, 1, 1]).astype(np.float32)
        yield obs, action, float(rng.normal()), next_obs, ends and not truncate, ends and truncate
        obs = next_obs


def time_sampling(sample: Callable[[int], object], batch_size: int, repeats: int) -> float:
    """Median milliseconds per call."""
    for _ in range(3):
        sample(batch_size)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        sample(batch_size)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def measure(name: str, build: Callable[[], tuple], args: argparse.Namespace) -> dict:
    gc.collect()
    before = resident_bytes()
    buffer, add, samplers, allocated = build()
    after_alloc = resident_bytes()
    # Only the add calls are timed, not making the transitions.
    fill_s = 0.0
    for transition in transitions(args.fill, args.episode_length, args.seed):
        start = time.perf_counter()
        add(*transition)
        fill_s += time.perf_counter() - start
    after_fill = resident_bytes()
    result = {
        "allocated_bytes": allocated,
        "bytes_per_transition": allocated / args.capacity,
        "kib_per_transition": allocated / args.capacity / 1024,
        "resident_bytes_at_construction": None if before is None else after_alloc - before,
        "resident_bytes_per_filled_transition": (
            None if before is None else (after_fill - after_alloc) / args.fill
        ),
        "fill_s": fill_s,
        "add_us": 1e6 * fill_s / args.fill,
        "sample_ms": {
            f"{label}_batch_{batch}": time_sampling(sample, batch, args.repeats)
            for label, sample in samplers.items()
            for batch in (32, 256)
        },
    }
    print(f"{name:>16}: {result['kib_per_transition']:8.2f} KiB/transition allocated", end="")
    if result["resident_bytes_per_filled_transition"] is not None:
        print(
            f", {result['resident_bytes_per_filled_transition'] / 1024:8.2f} KiB resident", end=""
        )
    print(f", add {result['add_us']:.1f} us")
    for label, ms in result["sample_ms"].items():
        print(f"{'':>18}sample {label}: {ms:.3f} ms")
    del buffer, add, samplers
    gc.collect()
    return result


def build_ours(args: argparse.Namespace) -> Callable[[], tuple]:
    def build() -> tuple:
        memory = ReplayMemory(args.capacity, OBS_SHAPE, (3,), np.float32, seed=args.seed)
        samplers = {
            "numpy": memory.sample,
            "torch": lambda batch: memory.sample(batch).to_torch(),
        }
        return memory, memory.add, samplers, memory.nbytes

    return build


def build_sb3(args: argparse.Namespace, optimize: bool) -> Callable[[], tuple]:
    def build() -> tuple:
        buffer = ReplayBuffer(
            args.capacity,
            gym.spaces.Box(0, 255, OBS_SHAPE, np.uint8),
            gym.spaces.Box(np.array([-1, 0, 0]), np.array([1, 1, 1]), dtype=np.float32),
            device="cpu",
            optimize_memory_usage=optimize,
            # SB3 cannot combine both (its issue 934); the plain buffer keeps timeout handling.
            handle_timeout_termination=not optimize,
        )

        def add(obs, action, reward, next_obs, terminated, truncated) -> None:
            buffer.add(
                obs[None],
                next_obs[None],
                action[None],
                np.array([reward]),
                np.array([terminated or truncated]),
                [{"TimeLimit.truncated": truncated and not terminated}],
            )

        return buffer, add, {"torch": buffer.sample}, array_bytes(buffer)

    return build


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--capacity", type=int, default=100_000)
    parser.add_argument("--fill", type=int, default=10_000, help="transitions added to each")
    parser.add_argument("--episode-length", type=int, default=500, help="mean episode length")
    parser.add_argument("--repeats", type=int, default=50, help="timed sample() calls")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).parent / "results" / "replay_memory.json"
    )
    args = parser.parse_args()
    args.fill = min(args.fill, args.capacity)
    torch.set_num_threads(1)
    machine = host()  # before the run: its load figure is the machine's, not ours

    print(
        f"capacity {args.capacity}, obs {OBS_SHAPE} uint8, action Box(3) float32, fill {args.fill}"
    )
    results = {
        "pixeldrive": measure("pixeldrive", build_ours(args), args),
        "sb3_optimized": measure("sb3 optimized", build_sb3(args, optimize=True), args),
        "sb3": measure("sb3", build_sb3(args, optimize=False), args),
    }
    ours = results["pixeldrive"]["bytes_per_transition"]
    optimized = results["sb3_optimized"]["bytes_per_transition"]
    plain = results["sb3"]["bytes_per_transition"]
    summary = {
        "ours_over_sb3_optimized": ours / optimized,
        "sb3_optimized_over_ours": optimized / ours,
        "sb3_over_ours": plain / ours,
        "target_bytes_per_transition": TARGET_BYTES_PER_TRANSITION,
        "meets_bytes_target": ours <= TARGET_BYTES_PER_TRANSITION,
        "target_times_less_than_sb3_optimized": TARGET_RATIO_VS_SB3_OPTIMIZED,
        "meets_ratio_target": optimized / ours >= TARGET_RATIO_VS_SB3_OPTIMIZED,
    }
    print(
        f"ours / sb3 optimized = {summary['ours_over_sb3_optimized']:.3f} "
        f"({summary['sb3_optimized_over_ours']:.2f}x less; target >= "
        f"{TARGET_RATIO_VS_SB3_OPTIMIZED}x), {summary['sb3_over_ours']:.2f}x less than sb3 plain; "
        f"{ours / 1024:.2f} KiB/transition (target <= 17 KiB)"
    )
    report = {
        "benchmark": "replay_memory",
        "config": {
            "capacity": args.capacity,
            "fill": args.fill,
            "episode_length_mean": args.episode_length,
            "sample_repeats": args.repeats,
            "obs_shape": list(OBS_SHAPE),
            "obs_dtype": "uint8",
            "action": "Box(3) float32",
        },
        "counting": {
            "allocated_bytes": "sum of ndarray.nbytes over every array the buffer holds",
            "resident_bytes_per_filled_transition": "resident set growth while filling / fill",
            "sample_ms": "median wall time per sample() call; sb3 returns torch tensors",
        },
        "results": results,
        "summary": summary,
        "environment": machine | {
            "numpy": np.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            # Other processes on the machine make the timings noisy; the sizes are exact.
            "load_average_at_end": list(os.getloadavg()),
        },
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
