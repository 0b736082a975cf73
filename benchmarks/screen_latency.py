"""Screen agent latency: grab → preprocess → CNN forward → actuator send, on Xvfb.

The game is `pixeldrive window` on a private virtual display, driven through XTest. One loop
is: grab the window (re-resolving its position every grab, as Screen-v0 does), preprocess to
128×128 gray, push onto the 4-frame stack, run the default Mnih Q network
(`build_q_network((4, 128, 128), 1053)`, batch 1, one CPU thread), take the greedy action and
send it through the keyboard actuator. Loops run back to back, so the rate is the most the
loop can do; Screen-v0 itself then runs at 20 Hz to show the rate it holds and its overruns
(its loop figure also counts the reward source). Capture alone is timed for a 128×128 region and an 800×600 window.

    python benchmarks/screen_latency.py [--loops 1000] [--seconds 2] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from host import host

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TARGET_P99_MS = 10.0


def percentiles(ms: list[float]) -> dict:
    a = np.asarray(ms)
    return {"p50_ms": float(np.percentile(a, 50)), "p99_ms": float(np.percentile(a, 99)),
            "mean_ms": float(a.mean()), "max_ms": float(a.max())}


def agent_loop(title: str, display: str, loops: int, net, table) -> dict:
    import torch
    from pixeldrive.actuation import Controls, XTestKeyboard
    from pixeldrive.capture import ScreenCapture

    from pixeldrive.envs.preprocess import preprocess_frame
    from pixeldrive.envs.stack import FrameStacker

    stacker = FrameStacker(4, 128, 128)
    parts: dict[str, list[float]] = {"grab": [], "preprocess": [], "forward": [], "send": []}
    total: list[float] = []
    with ScreenCapture(window=title, display=display, match="exact", refresh_every=1) as cap, \
            XTestKeyboard(display) as keyboard, torch.inference_mode():
        stacker.reset(preprocess_frame(cap.grab().image))
        for i in range(loops + 20):
            t0 = time.perf_counter()
            frame = cap.grab()
            t1 = time.perf_counter()
            obs = stacker.push(preprocess_frame(frame.image, 128))
            t2 = time.perf_counter()
            q = net(torch.from_numpy(obs).unsqueeze(0))
            action = table[int(q.argmax())]
            t3 = time.perf_counter()
            keyboard.send(Controls.from_array(action))
            t4 = time.perf_counter()
            if i < 20:
                continue  # warm-up: first grabs set up shared memory, first forwards allocate
            total.append(1e3 * (t4 - t0))
            for name, (a, b) in zip(parts, ((t0, t1), (t1, t2), (t2, t3), (t3, t4)), strict=True):
                parts[name].append(1e3 * (b - a))
    return {"size": list(frame.region.size), "loops": loops, **percentiles(total),
            "achieved_hz": 1e3 / float(np.mean(total)),
            "parts_p50_ms": {k: float(np.percentile(v, 50)) for k, v in parts.items()},
            "parts_p99_ms": {k: float(np.percentile(v, 99)) for k, v in parts.items()}}


def capture_only(display: str, seconds: float, **where) -> dict:
    from pixeldrive.capture import ScreenCapture

    grabs: list[float] = []
    with ScreenCapture(display=display, **where) as cap:
        for _ in range(10):
            cap.grab()
        end = time.perf_counter() + seconds
        start = time.perf_counter()
        while time.perf_counter() < end:
            t = time.perf_counter()
            frame = cap.grab()
            grabs.append(1e3 * (time.perf_counter() - t))
        elapsed = time.perf_counter() - start
    return {"size": list(frame.region.size), "frames": len(grabs),
            "fps": len(grabs) / elapsed, **percentiles(grabs)}


def screen_env(title: str, display: str, seconds: float, hz: float, net, table) -> dict:
    import torch

    from pixeldrive.envs.screen import ScreenEnv

    steps = int(seconds * hz)
    loops, overruns = [], 0
    with ScreenEnv("pixeldrive", title=title, display=display, control_hz=hz,
                   max_steps=steps + 1) as env, torch.inference_mode():
        obs, _ = env.reset()
        for _ in range(steps):
            action = table[int(net(torch.from_numpy(obs).unsqueeze(0)).argmax())]
            obs, _, _, _, info = env.step(action)
            loops.append(info["loop_ms"])
            overruns = info["overruns"]
    return {"target_hz": hz, "steps": steps, "achieved_hz": info["achieved_hz"],
            "overruns": overruns, "loop": percentiles(loops)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--loops", type=int, default=1000, help="timed loops at 128x128")
    ap.add_argument("--loops-large", type=int, default=300, help="timed loops at 800x600")
    ap.add_argument("--seconds", type=float, default=2.0, help="per capture-only measurement")
    ap.add_argument("--env-seconds", type=float, default=4.0, help="Screen-v0 run at 20 Hz")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" /
                                         "screen_latency.json"))
    args = ap.parse_args()

    import torch
    from pixeldrive.capture import VirtualDisplay
    from pixeldrive.models import build_q_network

    from pixeldrive.window import launch_window, stop_process

    # One thread: the game needs the other core; two threads fight it and the p99 explodes.
    torch.set_num_threads(1)
    net = build_q_network((4, 128, 128), 1053).eval()
    levels = (np.linspace(-1, 1, 13), np.linspace(0, 1, 9), np.linspace(0, 1, 9))
    table = np.stack([g.ravel() for g in np.meshgrid(*levels, indexing="ij")], 1).astype(
        np.float32)

    results: dict = {"machine": host() | {"display": "Xvfb 1024x768x24"}}
    # One game window at a time, as in real use: a second one would only take CPU away.
    with VirtualDisplay(size=(1024, 768)) as vd:
        game = launch_window(["--size", "128x128"], "bench 128", vd.name)
        try:
            results["loop_128"] = agent_loop("bench 128", vd.name, args.loops, net, table)
            results["capture_region_128"] = capture_only(vd.name, args.seconds,
                                                         region="0,0,128,128")
            results["screen_v0_20hz"] = screen_env("bench 128", vd.name, args.env_seconds, 20.0,
                                                   net, table)
        finally:
            stop_process(game)
        game = launch_window(["--size", "800x600"], "bench 800", vd.name)
        try:
            results["loop_800x600"] = agent_loop("bench 800", vd.name, args.loops_large, net,
                                                 table)
            results["capture_window_800x600"] = capture_only(vd.name, args.seconds,
                                                             window="bench 800", match="exact")
        finally:
            stop_process(game)
    p99 = results["loop_128"]["p99_ms"]
    results["target"] = {"loop_128_p99_ms": TARGET_P99_MS, "met": p99 <= TARGET_P99_MS}

    for key in ("loop_128", "loop_800x600"):
        r = results[key]
        w, h = r["size"]
        print(f"loop {w}x{h}: p50 {r['p50_ms']:.2f} ms  p99 {r['p99_ms']:.2f} ms  "
              f"{r['achieved_hz']:.0f} Hz  (p50 grab {r['parts_p50_ms']['grab']:.2f}, "
              f"preprocess {r['parts_p50_ms']['preprocess']:.2f}, forward "
              f"{r['parts_p50_ms']['forward']:.2f}, send {r['parts_p50_ms']['send']:.2f} ms)")
    for key in ("capture_region_128", "capture_window_800x600"):
        r = results[key]
        w, h = r["size"]
        print(f"capture only {w}x{h}: {r['fps']:.0f} fps  p50 {r['p50_ms']:.2f} ms  "
              f"p99 {r['p99_ms']:.2f} ms")
    r = results["screen_v0_20hz"]
    print(f"Screen-v0 at 20 Hz: {r['achieved_hz']:.2f} Hz achieved, {r['overruns']} overruns, "
          f"loop p50 {r['loop']['p50_ms']:.2f} ms p99 {r['loop']['p99_ms']:.2f} ms")
    print(f"target p99 <= {TARGET_P99_MS:g} ms at 128x128: "
          f"{'met' if results['target']['met'] else 'NOT met'} ({p99:.2f} ms)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
