"""`pixeldrive sim`: drive the built-in sim with a scripted controller."""

from __future__ import annotations

import argparse
import json

from ..sim import CAMERAS, DIFFICULTIES
from .common import CAMERA_HELP, DIFFICULTY_HELP, HelpFormatter, console, track_arg


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim", help="drive the built-in sim with a scripted controller (and record a video)",
        description="Drive the built-in racing sim with a scripted controller and print the "
        "lap time, lap progress and speed of every episode. With --video, the colour view is "
        "written as an mp4 (written to a temporary name, renamed when complete).",
        formatter_class=HelpFormatter)
    p.add_argument("--controller", choices=("expert", "random", "zero"), default="expert",
                   help="expert: pure pursuit with a curvature speed profile (uses ground truth)")
    p.add_argument("--episodes", type=int, default=1, help="episodes to drive")
    p.add_argument("--video", metavar="PATH", help="write an mp4 of the episodes")
    p.add_argument("--track-seed", type=track_arg, default=0,
                   help="track seed (int) or a named track: circle, oval, classic")
    p.add_argument("--difficulty", choices=DIFFICULTIES, default="normal",
                   help=DIFFICULTY_HELP)
    p.add_argument("--camera", choices=CAMERAS, default="chase",
                   help=CAMERA_HELP)
    p.add_argument("--laps", type=int, default=1, help="laps per episode")
    p.add_argument("--max-steps", type=int, default=3000, help="env steps before truncation")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode's reset")
    p.add_argument("--json", action="store_true", help="print one JSON object per episode")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..drive import sim_demo

    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")

    def show(st) -> None:
        if args.json:
            print(json.dumps(st.as_dict()))
            return
        lap = f"{st.lap_time:.1f} s" if st.lap_time is not None else "—"
        console.print(
            f"episode {st.episode}: track {st.track_seed}  lap time {lap}  "
            f"progress {st.laps_done:.3f} laps  mean speed {st.mean_speed * 3.6:.0f} km/h  "
            f"max {st.max_speed * 3.6:.0f} km/h  steps {st.steps}  end: {st.termination}")

    sim_demo(args.controller, args.episodes, args.video, args.track_seed, args.difficulty,
             args.camera, args.seed, args.laps, args.max_steps, on_episode=show)
    if args.video:
        console.print(f"video written to {args.video}")
    return 0
