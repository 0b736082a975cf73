"""The learning benchmark's honest mode: several training seeds of one agent driven over the
test tracks (`pixeldrive.track_sets.TEST`: 20 normal, 20 mirrored, 10 hard tracks no run
trained on or chose a checkpoint on), reported as the interquartile mean and 95 % stratified
bootstrap interval over seeds of lap completion and of speed against the expert
(`pixeldrive.stats`), with the worst seed, and where and why each failed track was lost
(`pixeldrive.failures`: a frame strip and a speed / steer / brake trace, on a markdown page).

    # train seeds 0-4 of the td3 preset one after another (resumes; finished seeds skipped),
    # each choosing `best` on the validation tracks, then drive each best over the test set
    python benchmarks/learning.py --preset td3 --seeds 0-4 --steps 100000 --keep runs/sweep
    # only the test: run folders (their `best`), a sweep folder, or shipped agents
    python benchmarks/learning.py --runs runs/sweep/td3 --label td3
    python benchmarks/learning.py --runs pretrained/td3-scratch --label td3-scratch

Writes `--test-out/learning-test-LABEL.json` and the folder `learning-test-LABEL/` (the
failures page `failures.md`, its pictures, and each seed's results, which a rerun reuses
while the checkpoint and the tracks are the same).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from pixeldrive.checkpoint import CheckpointError, read_meta
from pixeldrive.failures import write_failure_page
from pixeldrive.fileio import atomic_write_text
from pixeldrive.saved import load_agent, resolve
from pixeldrive.stats import aggregate
from pixeldrive.track_set_eval import evaluate_on_track_set
from pixeldrive.track_sets import TEST


def find_runs(paths: list[str], pick: str) -> dict[str, str]:
    """Seed label → checkpoint: a shipped agent (`pretrained/...`), a checkpoint, a run folder
    (its `pick`: best or latest) or a folder of run folders (a sweep's), each as found."""
    out: dict[str, str] = {}
    for given in paths:
        p = Path(given)
        if given == "pretrained" or given.startswith("pretrained/") or (p / "meta.json").exists():
            out[given.rstrip("/").replace("/", "-")] = given
        elif (p / "checkpoints").is_dir():
            out[p.name] = str(p / pick)
        elif p.is_dir() and (subs := sorted(d for d in p.iterdir() if (d / "checkpoints").is_dir())):
            out.update({d.name: str(d / pick) for d in subs})
        else:
            raise SystemExit(f"--runs {given}: not a checkpoint, a run folder (with checkpoints/) "
                             "or a folder of run folders; give e.g. runs/sweep/td3 or "
                             "pretrained/td3-scratch")
    return out


def evaluate_seeds(label: str, runs: dict[str, str], args: argparse.Namespace,
                   command: str, machine: dict[str, Any]) -> dict[str, Any]:
    folder = Path(args.test_out) / f"learning-test-{label}"
    seeds: dict[str, Any] = {}
    failures: list[dict[str, Any]] = []
    for name, spec in runs.items():
        try:
            seeds[name] = _one_seed(name, spec, folder, args)
        except CheckpointError as exc:
            raise SystemExit(f"--runs: {exc}") from None
        failures += [{**f, "label": name, **{k: f"failures/{name}/{f[k]}" for k in
                                             ("strip", "trace_csv", "trace_png") if k in f}}
                     for f in seeds[name]["failures"]]
    groups = [g.name for g in TEST.groups]
    result = {
        "benchmark": "learning-test", "label": label, "command": command, "machine": machine,
        "finished": time.strftime("%Y-%m-%d %H:%M:%S"),
        "test_set": {g.name: {"seeds": g.seeds, "difficulty": g.difficulty} for g in TEST.groups},
        "tracks_per_group": args.test_per_group,
        "aggregate": aggregate({n: s["per_episode"] for n, s in seeds.items()}, groups),
        "seeds": seeds, "failures_page": f"{folder.name}/failures.md"}
    write_failure_page(failures, folder / "failures.md",
                       f"{label}: test-set failures ({len(runs)} seeds)")
    out = Path(args.test_out) / f"learning-test-{label}.json"
    atomic_write_text(out, json.dumps(result, indent=1, allow_nan=False) + "\n")
    show(result)
    print(f"wrote {out} and {folder / 'failures.md'}")
    return result


def _one_seed(name: str, spec: str, folder: Path, args: argparse.Namespace) -> dict[str, Any]:
    ckpt = resolve(spec)
    cache = folder / "seeds" / f"{name}.json"
    key = {"checkpoint": str(ckpt.resolve()), "steps": read_meta(ckpt).get("counters", {})
           .get("steps"), "tracks_per_group": args.test_per_group, "test_set": TEST.seeds}
    if cache.exists() and (old := json.loads(cache.read_text())).get("key") == key:
        print(f"{name}: {ckpt} already driven over the test set, reused")
        return old["result"]
    cfg, agent, _ = load_agent(spec, args.device)
    started = time.perf_counter()

    def line(row: dict[str, Any]) -> None:
        pace = row.get("speed_vs_expert")
        print(f"{name} {row['group']:>8} track {row['track_seed']}: "
              f"{'lapped' if row['lap_completed'] else row['termination']:<9} progress "
              f"{row['progress']:.2f}" + (f", {pace:.2f}x the expert" if pace else ""),
              flush=True)

    res = evaluate_on_track_set(cfg, agent.greedy(), TEST, args.test_per_group,
                                folder / "failures" / name, line)
    res = {"checkpoint": str(ckpt), "seconds": time.perf_counter() - started, **res}
    cache.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(cache, json.dumps({"key": key, "result": res}, allow_nan=False))
    return res


def fmt_ci(fig: dict[str, Any], spec: str) -> str:
    if fig["iqm"] is None:
        return "-"
    lo, hi = fig["ci95"]
    return f"{fig['iqm']:{spec}} [{lo:{spec}}, {hi:{spec}}]"


def show(result: dict[str, Any]) -> None:
    agg = result["aggregate"]
    print(f"\n{result['label']}: {agg['seeds']} seed(s) on the test set "
          f"({'all' if not result['tracks_per_group'] else result['tracks_per_group']} tracks "
          "per group); IQM [95 % CI over seeds]"
          + (" (one seed: the interval shows no seed spread)" if agg["seeds"] == 1 else ""))
    for scope in ("all", *result["test_set"]):
        laps = agg["laps"] if scope == "all" else agg["laps"]["by_group"][scope]
        speed = agg["speed"] if scope == "all" else agg["speed"]["by_group"][scope]
        print(f"  {scope:>8}: lap completion {fmt_ci(laps, '.2f')}   speed vs expert (laps "
              f"driven) {fmt_ci(speed, '.3f')}")
    laps = agg["laps"]
    print(f"  worst seed: {laps['worst_seed']} (lap completion {laps['worst_seed_mean']:.2f} "
          "averaged over the groups)")
