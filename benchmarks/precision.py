"""The pixel encoder in bf16 against float32 on this machine: what `network.precision: auto`
should pick.

Times, for the Q network the DQN presets train (`build_q_network`, the 4x128x128 Mnih encoder
and a linear head to the 1053 controls) in each precision:

* one update: forward + backward + the optimizer step on a ready batch of 32 (`--batch`);
* one acting forward pass: a batch of one, no grad, as every greedy env step costs.

The two precisions are timed in interleaved rounds (`--rounds`, each `--repeats` calls), and
the ratio bf16 / fp32 is the median of the per-round ratios, so a change in machine load
cancels out. The JSON records the host (`benchmarks/host.py`), with `native_bf16`: what
`auto` resolves to here. Where bf16 is not native (no avx512_bf16 or AMX on x86), oneDNN
still runs it, in software, and the ratio shows the cost of picking it.

    python benchmarks/precision.py [--rounds 5] [--repeats 10] [--threads 2] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch
from host import host
from pixeldrive.models import build_q_network

from pixeldrive.agents.base import make_optimizer, resolve_precision
from pixeldrive.config_sections import OptimizerConfig
from pixeldrive.fileio import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]

PRECISIONS = ("fp32", "bf16")


def calls(precision: str, batch: int) -> dict[str, Callable[[], None]]:
    torch.manual_seed(0)
    net = build_q_network((4, 128, 128), 1053, precision=precision)
    opt = make_optimizer(net.parameters(), OptimizerConfig(learning_rate=1e-4))
    obs = torch.randint(0, 256, (batch, 4, 128, 128), dtype=torch.uint8)
    one = obs[:1].clone()

    def update() -> None:
        loss = net(obs).pow(2).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    def act() -> None:
        with torch.no_grad():
            net(one)

    return {"update": update, "act": act}


def per_call_ms(fn: Callable[[], None], repeats: int) -> float:
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats * 1000.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5, help="interleaved timing rounds")
    ap.add_argument("--repeats", type=int, default=10, help="calls per round and precision")
    ap.add_argument("--batch", type=int, default=32, help="update batch size")
    ap.add_argument("--threads", type=int, default=2, help="torch threads")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/precision.json")
    args = ap.parse_args()
    if min(args.rounds, args.repeats, args.batch, args.threads) < 1:
        ap.error("--rounds, --repeats, --batch and --threads must each be at least 1")
    torch.set_num_threads(args.threads)
    machine = host("cpu")

    fns = {p: calls(p, args.batch) for p in PRECISIONS}
    for p in PRECISIONS:  # warm-up: oneDNN picks and caches its kernels on the first calls
        for fn in fns[p].values():
            fn()
            fn()
    times: dict[str, dict[str, list[float]]] = {p: {"update": [], "act": []} for p in PRECISIONS}
    for r in range(args.rounds):
        for kind, repeats in (("update", args.repeats), ("act", args.repeats * 5)):
            for p in PRECISIONS:
                times[p][kind].append(per_call_ms(fns[p][kind], repeats))
        print(f"round {r + 1}/{args.rounds}: update fp32 {times['fp32']['update'][-1]:.1f} ms, "
              f"bf16 {times['bf16']['update'][-1]:.1f} ms", flush=True)

    results: dict = {"benchmark": "precision", "machine": machine,
                     "settings": vars(args) | {"out": str(args.out)},
                     "auto_resolves_to": resolve_precision("auto", "cpu")}
    for kind in ("update", "act"):
        ratios = [b / f for b, f in zip(times["bf16"][kind], times["fp32"][kind], strict=True)]
        results[kind] = {
            **{f"{p}_ms": round(statistics.median(times[p][kind]), 2) for p in PRECISIONS},
            "bf16_over_fp32": round(statistics.median(ratios), 3),
        }
    faster = "bf16" if results["update"]["bf16_over_fp32"] < 1.0 else "fp32"
    results["faster_update"] = faster
    print(f"{machine['cpu_model']} (native bf16: {machine['native_bf16']})")
    for kind in ("update", "act"):
        k = results[kind]
        print(f"  {kind:6}  fp32 {k['fp32_ms']:7.2f} ms   bf16 {k['bf16_ms']:7.2f} ms   "
              f"bf16/fp32 {k['bf16_over_fp32']:.2f}")
    print(f"  auto picks {results['auto_resolves_to']}; the faster update here is {faster}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
