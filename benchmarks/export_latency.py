"""Batch-1 latency of an exported policy: torch against onnxruntime, and their agreement.

For each shipped agent (`pretrained`: the TD3 actor; `pretrained/d3qn-scratch`: the dueling Q
network), one acting forward pass (a batch of one, the stacked uint8 observation, no grad) is
timed in

* `torch_agent`: the agent as `pixeldrive play` runs it (precision `auto`: bf16 autocast
  where the CPU has it natively);
* `torch_fp32`: the float32 graph that `pixeldrive export` writes;
* `onnxruntime`: `policy.onnx`, CPU execution provider.

The three are timed in interleaved rounds (`--rounds`, each `--repeats` calls); the figure is
the median per-call time. The agreement is measured on `--frames` real sim frames (the expert
driving): the largest |onnx − torch fp32| difference, and for the Q network whether the
argmax matches on every frame. Threads: `--threads` for torch and onnxruntime alike.

    python benchmarks/export_latency.py [--rounds 5] [--repeats 50] [--threads 1] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch
from host import host
from precision import per_call_ms

from pixeldrive.export import expert_observations, export_model, policy_graph
from pixeldrive.fileio import atomic_write_text
from pixeldrive.saved import load_agent

ROOT = Path(__file__).resolve().parents[1]
AGENTS = ("pretrained", "pretrained/d3qn-scratch")


def measure(name: str, frames: np.ndarray, args: argparse.Namespace, tmp: Path) -> dict:
    _, agent, _ = load_agent(name)
    path = export_model(name, tmp / name.replace("/", "-"), "onnx")
    options = ort.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = args.threads
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    graph = policy_graph(agent)
    one = frames[:1]
    one_t = torch.from_numpy(one)
    net = agent.policy_module()

    @torch.no_grad()
    def torch_agent() -> object:
        return net(one_t)

    @torch.no_grad()
    def torch_fp32() -> object:
        return graph(one_t)

    fns = {"torch_agent": torch_agent, "torch_fp32": torch_fp32,
           "onnxruntime": lambda: session.run(None, {"obs": one})}
    for fn in fns.values():  # warm-up: kernels picked and cached on the first calls
        for _ in range(5):
            fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(args.rounds):
        for k, fn in fns.items():
            times[k].append(per_call_ms(fn, args.repeats))

    with torch.no_grad():
        expected = graph(torch.from_numpy(frames))
    got = session.run(None, {"obs": frames})
    row: dict = {"agent": name, "algorithm": agent.__class__.__name__,
                 "onnx_mib": round(path.stat().st_size / 2**20, 1),
                 **{f"{k}_ms": round(statistics.median(v), 3) for k, v in times.items()}}
    if agent.discrete:
        q, action = expected
        row["max_abs_diff_q"] = float(np.abs(got[0] - q.numpy()).max())
        row["argmax_identical"] = bool(np.array_equal(got[1], action.numpy()))
    else:
        row["max_abs_diff_controls"] = float(np.abs(got[0] - expected.numpy()).max())
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5, help="interleaved timing rounds")
    ap.add_argument("--repeats", type=int, default=50, help="calls per round and runtime")
    ap.add_argument("--threads", type=int, default=1, help="torch and onnxruntime threads")
    ap.add_argument("--frames", type=int, default=200, help="sim frames for the agreement")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/export_latency.json")
    args = ap.parse_args()
    if min(args.rounds, args.repeats, args.threads, args.frames) < 1:
        ap.error("--rounds, --repeats, --threads and --frames must each be at least 1")
    torch.set_num_threads(args.threads)
    machine = host("cpu")
    frames = expert_observations(args.frames)
    with tempfile.TemporaryDirectory() as tmp:
        rows = [measure(name, frames, args, Path(tmp)) for name in AGENTS]
    results = {"benchmark": "export_latency", "machine": machine,
               "onnxruntime": ort.__version__, "settings": vars(args) | {"out": str(args.out)},
               "agents": rows}
    print(f"{machine['cpu_model']}, {args.threads} thread(s), batch 1")
    for r in rows:
        agree = (f"max |Δq| {r['max_abs_diff_q']:.1e}, argmax identical: {r['argmax_identical']}"
                 if "max_abs_diff_q" in r else f"max |Δ| {r['max_abs_diff_controls']:.1e}")
        print(f"  {r['agent']:24} torch (as played) {r['torch_agent_ms']:6.2f} ms  torch fp32 "
              f"{r['torch_fp32_ms']:6.2f} ms  onnxruntime {r['onnxruntime_ms']:6.2f} ms  {agree}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
