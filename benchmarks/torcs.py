"""TORCS laps: an agent against a TORCS robot and the full-throttle baseline, per track.

For every track: the agent (`--checkpoint`, or `--policy random|full-throttle`) drives TORCS
headless for one episode of `--seconds` through the same code as `pixeldrive play --source
screen --game torcs --headless --track T` (`play_screen` with `ScreenPlayOptions`), so its
figures are the CLI's: laps completed (the HUD's lap counter), laps without one off-road step
(the profile's pixel reward source), lap times, top and mean HUD speed. Beside it, on the
same track and car (car7-trb1), a TORCS robot (`--robot`, default inferno 9) races
`--robot-laps` laps in text mode and TORCS's own results give its laps, best lap, total time,
top speed and damage; and the full-throttle baseline (accelerator 1, steer 0, brake 0) drives
through the same Screen-v0 on `--baseline-tracks`. `--timing-steps N` then drives the first
drive track episode after episode until N steps, for the loop's overruns and p99 beside the
game.

    python benchmarks/torcs.py --policy full-throttle --tracks g-track-1,e-track-2 \\
        --lock /tmp/torcs.lock
    python benchmarks/torcs.py --checkpoint pretrained/torcs
    python benchmarks/torcs.py --robot-only          # the robot on all training road tracks
    python benchmarks/torcs.py --checkpoint pretrained/torcs --tracks g-track-1 \
        --baseline-tracks none --timing-steps 3000 --out benchmarks/results/torcs-timing.json

A real-time TORCS run takes 1.5 cores; `--lock FILE` holds an flock on FILE for each one, so
runs of several users on one machine take turns. Writes benchmarks/results/torcs.json.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from host import host

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pixeldrive.checkpoint import atomic_write_text  # noqa: E402

# The road tracks agents train and are scored on; the other road tracks TORCS ships are held
# out and never driven here. Oval and dirt tracks are all allowed.
TRAINING_ROAD_TRACKS = ("g-track-1", "g-track-2", "g-track-3", "e-track-1", "e-track-2",
                        "e-track-3", "e-track-4", "e-track-6", "eroad")
OPEN_CATEGORIES = ("oval", "dirt")


def check_tracks(names: list[str]) -> list[str]:
    """The tracks, or SystemExit naming one that is held out or unknown."""
    from pixeldrive.games import load_profile
    from pixeldrive.launch import available_tracks

    launch = load_profile("torcs").launch
    assert launch is not None and launch.tracks is not None
    found = available_tracks(launch.tracks)
    for name in names:
        if name not in found:
            raise SystemExit(f"--tracks: TORCS has no track {name!r}")
        if found[name] not in OPEN_CATEGORIES and name not in TRAINING_ROAD_TRACKS:
            raise SystemExit(f"--tracks: {name} is a held-out road track; use the training "
                             f"road tracks ({', '.join(TRAINING_ROAD_TRACKS)}) or an oval "
                             f"or dirt track")
    return names


@contextlib.contextmanager
def locked(path: str | None) -> Iterator[None]:
    if path is None:
        yield
        return
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def drive(track: str, policy: str, checkpoint: str | None, seconds: float,
          lock: str | None, game: str = "torcs", episodes: int = 1) -> dict[str, Any]:
    """`episodes` `play --source screen` episodes on `track` (the race restarted between
    them), each at most `seconds`: their reports in `per_episode`, and their sums (laps, steps,
    seconds, overruns), the best lap, the top speed, the mean speed over all steps and the
    worst loop p99."""
    from pixeldrive.games import load_profile
    from pixeldrive.play_screen import ScreenPlayOptions, play_screen

    hz = load_profile(game).control_hz
    options = ScreenPlayOptions(game=game, checkpoint=checkpoint, policy=policy,  # type: ignore[arg-type]
                                headless=True, track=track, episodes=episodes,
                                max_steps=max(1, round(seconds * hz)))
    with locked(lock):
        t0 = time.monotonic()
        reports = play_screen(options, log=lambda line: print(line, file=sys.stderr))
        wall = time.monotonic() - t0
    if not reports:
        return {"error": "no episode completed"}
    eps = [r.as_dict() for r in reports]
    times = [t for e in eps for t in (e.get("lap_times") or [])]
    steps = sum(e["steps"] for e in eps)

    def total(key: str) -> Any:  # None where an episode has none (no HUD field, no detector)
        values = [e.get(key) for e in eps]
        return None if None in values else sum(values)

    speeds = [(e["mean_speed_kmh"], e["steps"]) for e in eps if e.get("mean_speed_kmh") is not None]
    tops = [e["max_speed_kmh"] for e in eps if e.get("max_speed_kmh") is not None]
    p99s = [e["loop_p99_ms"] for e in eps if e.get("loop_p99_ms") is not None]
    return {"episodes": len(eps), "laps": total("laps"), "lap_times": times,
            "best_lap": min(times) if times else None, "clean_laps": total("clean_laps"),
            "off_road_steps": total("off_road_steps"), "steps": steps,
            "seconds": sum(e["seconds"] for e in eps), "max_speed_kmh": max(tops, default=None),
            "mean_speed_kmh": round(sum(v * n for v, n in speeds)
                                    / max(1, sum(n for _, n in speeds)), 1) if speeds else None,
            "termination": ", ".join(str(e["termination"]) for e in eps),
            "loop_p99_ms": max(p99s, default=None), "overruns": sum(e["overruns"] for e in eps),
            "wall_seconds": round(wall, 1), "per_episode": eps}


def timing(track: str, policy: str, checkpoint: str | None, steps: int, lock: str | None,
           game: str = "torcs") -> dict[str, Any]:
    """The agent drives `track` episode after episode (a race restart between them) until
    at least `steps` steps: overruns summed, and the worst episode's loop p99, which bounds
    the p99 over all the steps (no episode has more than 1 % of its steps above it)."""
    from pixeldrive.games import load_profile
    from pixeldrive.play_screen import ScreenPlayOptions, play_screen

    profile = load_profile(game)
    episode_steps = profile.max_steps or steps
    reports: list[dict[str, Any]] = []

    class Enough(Exception):
        pass

    def on_episode(report: Any) -> None:
        reports.append(report.as_dict())
        if sum(r["steps"] for r in reports) >= steps:
            raise Enough

    options = ScreenPlayOptions(game=game, checkpoint=checkpoint, policy=policy,  # type: ignore[arg-type]
                                headless=True, track=track, episodes=0,
                                max_steps=min(episode_steps, steps))
    with locked(lock):
        t0 = time.monotonic()
        try:
            play_screen(options, log=lambda line: print(line, file=sys.stderr),
                        on_episode=on_episode)
        except Enough:
            pass
        wall = time.monotonic() - t0
    return {"track": track, "episodes": len(reports), "steps": sum(r["steps"] for r in reports),
            "overruns": sum(r["overruns"] for r in reports),
            "loop_p99_ms_worst_episode": max(r["loop_p99_ms"] for r in reports),
            "loop_p50_ms_median_episode": float(np.median([r["loop_p50_ms"] for r in reports])),
            "mean_hz": float(np.mean([r["mean_hz"] for r in reports])),
            "wall_seconds": round(wall, 1), "per_episode": reports}


def robot(track: str, module: str, idx: int, laps: int) -> dict[str, Any]:
    from pixeldrive.games import load_profile
    from pixeldrive.launch.torcs_race import robot_race

    return robot_race(load_profile("torcs"), track, module, idx, laps).as_dict()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", default=",".join(TRAINING_ROAD_TRACKS),
                    help="comma-separated tracks (default: the training road tracks)")
    ap.add_argument("--checkpoint", help="the agent: a checkpoint, run folder or pretrained/NAME")
    ap.add_argument("--game", default="torcs", help="the TORCS profile the agent and the "
                    "baseline drive with (torcs: bumper view; torcs-chase: the chase view, with "
                    "the off-tarmac detector)")
    ap.add_argument("--policy", choices=("checkpoint", "random", "full-throttle", "road-follower"),
                    help="the agent without a checkpoint (default: checkpoint when given)")
    ap.add_argument("--seconds", type=float, default=150.0,
                    help="real-time seconds each agent episode drives (default 150)")
    ap.add_argument("--episodes", type=int, default=1,
                    help="agent episodes per track, the race restarted between them "
                    "(default 1); the baseline drives one")
    ap.add_argument("--baseline-tracks", default=None,
                    help="tracks for the full-throttle baseline (default: the first 3 the "
                    "agent drives; 'none' for none)")
    ap.add_argument("--drive-tracks", default=None,
                    help="tracks the agent drives (default: all of --tracks); the robot races "
                    "on all of --tracks")
    ap.add_argument("--robot", default="inferno", help="TORCS robot module (default inferno)")
    ap.add_argument("--robot-idx", type=int, default=9,
                    help="its slot driving car7-trb1 (inferno 9, berniw 9, damned 8, bt 8)")
    ap.add_argument("--robot-laps", type=int, default=3)
    ap.add_argument("--robot-only", action="store_true", help="only the robot races")
    ap.add_argument("--timing-steps", type=int, default=0,
                    help="after the tracks, the agent drives the first drive track episode "
                    "after episode for this many steps: overruns and loop p99 beside the game "
                    "(0: no timing run)")
    ap.add_argument("--lock", help="flock this file around each real-time TORCS run")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "torcs.json"))
    args = ap.parse_args()
    tracks = check_tracks([t for t in args.tracks.split(",") if t])
    policy = args.policy or ("checkpoint" if args.checkpoint else None)
    if not args.robot_only and policy is None:
        raise SystemExit("give --checkpoint PATH, --policy random|full-throttle, or "
                         "--robot-only")
    if args.baseline_tracks is None:
        baseline = None  # set below, from the tracks the agent drives
    elif args.baseline_tracks == "none":
        baseline = []
    else:
        baseline = check_tracks([t for t in args.baseline_tracks.split(",") if t])
    if args.robot_only:
        baseline = []
    drive_on = tracks if args.drive_tracks is None else check_tracks(
        [t for t in args.drive_tracks.split(",") if t])
    if baseline is None:
        baseline = [] if policy == "full-throttle" or args.robot_only else drive_on[:3]
    if args.checkpoint:
        from pixeldrive.checkpoint import CheckpointError
        from pixeldrive.saved import resolve

        try:
            resolve(args.checkpoint)
        except CheckpointError as exc:
            raise SystemExit(f"--checkpoint: {exc}") from None

    results: dict[str, Any] = {
        "benchmark": "torcs", "machine": host(),
        "agent": None if args.robot_only else {"policy": policy, "checkpoint": args.checkpoint, "game": args.game,
                                               "seconds": args.seconds, "episodes": args.episodes},
        "robot": {"module": args.robot, "idx": args.robot_idx, "laps": args.robot_laps},
        "car": "car7-trb1", "tracks": {}}
    for track in tracks:
        row: dict[str, Any] = {"robot": robot(track, args.robot, args.robot_idx,
                                              args.robot_laps)}
        r = row["robot"]
        print(f"{track}: {r['driver']} ({r['car']}) {r['laps']} laps, best lap "
              f"{r['best_lap']:.2f} s, total {r['total_time']:.1f} s, top "
              f"{r['top_speed_kmh']:.0f} km/h, mean {r['mean_speed_kmh']} km/h, damage "
              f"{r['damage']:.0f}")
        if not args.robot_only and track in drive_on:
            row["agent"] = drive(track, policy, args.checkpoint, args.seconds, args.lock, args.game,
                                 args.episodes)
            print(f"{track}: agent ({policy}) {_summary(row['agent'])}")
        if track in baseline:
            row["full_throttle"] = drive(track, "full-throttle", None, args.seconds, args.lock, args.game)
            print(f"{track}: full throttle {_summary(row['full_throttle'])}")
        results["tracks"][track] = row
    if args.timing_steps and not args.robot_only:
        t = results["timing"] = timing(drive_on[0], policy, args.checkpoint, args.timing_steps,
                                       args.lock, args.game)
        print(f"timing on {t['track']}: {t['steps']} steps in {t['episodes']} episodes, "
              f"{t['overruns']} overruns, loop p99 <= {t['loop_p99_ms_worst_episode']:.1f} ms "
              f"(the worst episode's), p50 {t['loop_p50_ms_median_episode']:.1f} ms")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps(results, indent=1) + "\n")
    print(f"-> {out}")


def _summary(r: dict[str, Any]) -> str:
    if "error" in r:
        return r["error"]
    best = f"{r['best_lap']:.2f} s" if r.get("best_lap") else "-"
    return (f"{r['laps']} laps ({r['clean_laps']} without leaving the tarmac), best lap {best}, "
            f"top {r['max_speed_kmh']} km/h, mean {r['mean_speed_kmh']} km/h, off-road "
            f"steps {r['off_road_steps']}/{r['steps']}, end {r['termination']}")


if __name__ == "__main__":
    main()
