"""`pixeldrive play`: a saved agent drives the sim, or any game on the screen."""

from __future__ import annotations

import argparse
import json
from typing import Any

from .common import (
    SCREEN_HELP,
    HelpFormatter,
    add_screen_arguments,
    console,
    device_arg,
    screen_session,
    set_threads,
    threads_arg,
    track_arg,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    from ..play_screen import POLICIES

    pl = sub.add_parser(
        "play", help="watch a saved agent drive the sim, or any game on the screen",
        description="Run a checkpoint greedily in the sim and print per-episode stats; "
        "--video writes a video of the drive. With --source screen the agent drives a game window "
        "instead (see the screen options below and docs/screen.md).",
        formatter_class=HelpFormatter)
    pl.add_argument("--source", default="sim", choices=("sim", "screen"))
    pl.add_argument("--checkpoint", help="checkpoint folder, run folder, RUN/best, or "
                    "`pretrained` (required for --source sim)")
    pl.add_argument("--episodes", type=int, default=1,
                    help="episodes to drive (--source screen: 0 runs until Ctrl-C)")
    pl.add_argument("--track-seed", type=track_arg, default=1000,
                    help="a seed, a named track (oval), or either with m before it for its mirror "
                         "image (m1005: right-hand corners)")
    pl.add_argument("--video", metavar="PATH", help="write the drive, in the sim's color "
                    "view, to this MP4 (--source sim)")
    pl.add_argument("--device", type=device_arg, default="cpu",
                    help="torch device, e.g. cpu or cuda")
    pl.add_argument("--trust-source", action="store_true", help="trust a checkpoint whose env.source names a Python module (gym:MODULE:ID), "
                   "which building its env imports (see docs/security.md)")

    g = pl.add_argument_group("screen (--source screen)", SCREEN_HELP)
    add_screen_arguments(g)
    g.add_argument("--policy", choices=POLICIES, default=None,
                   help="checkpoint (default when --checkpoint is given), random (default "
                   "otherwise: checks capture, keys and resets end to end), full-throttle "
                   "(accelerator down, wheel straight: the baseline), road-follower (the "
                   "profile's scripted pixel driver: reads the picture and the HUD speed) or "
                   "keyboard-passthrough (you drive; the loop sends nothing and measures)")
    g.add_argument("--json", action="store_true", help="print one JSON object per episode on "
                   "stdout (laps, lap_times, max_speed_kmh, mean_speed_kmh, off_road_steps, "
                   "clean_laps, "
                   "steps, termination, timing); progress stays on stderr")
    g.add_argument("--max-steps", type=int, help="steps per episode instead of the profile's")
    g.add_argument("--threads", "--torch-threads", dest="torch_threads", type=threads_arg, metavar="N",
                   default=1, help="torch CPU threads for the network (sim or screen); 1 keeps "
                   "its latency steady while the game or other runs use the other cores")
    pl.set_defaults(func=run_play)


def run_play(args: argparse.Namespace) -> int:
    if args.source == "screen":
        return run_play_screen(args)
    if args.checkpoint is None:
        raise ValueError("--checkpoint is required with --source sim")
    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1 with --source sim, got {args.episodes} "
                         "(0, until Ctrl-C, is for --source screen)")
    from ..envs.factory import make_env
    from ..episodes import run_episodes
    from ..saved import check_source_trusted, load_agent
    from ..video import DriveHud, VideoWriter

    set_threads(args.torch_threads)
    cfg, agent, ckpt = load_agent(args.checkpoint, args.device)
    check_source_trusted(cfg, ckpt, args.trust_source)
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps, evaluation=True,
                   track_seeds=[args.track_seed],
                   render_mode="rgb_array" if args.video else None)
    writer, hooks = None, {}
    if args.video:
        size = env.unwrapped.render_size
        writer = VideoWriter(args.video, env.metadata.get("render_fps", 10), size)
        hud = DriveHud(writer.write)  # speed, lap and step in the corner of every frame
        hooks = {"on_reset": hud.on_reset, "on_step": hud.on_step, "on_frame": hud.on_frame}
    try:
        for st in run_episodes(env, agent.greedy(), args.episodes, seed=0, **hooks):
            lap = f"{st.lap_time:.1f} s" if st.lap_time is not None else "—"
            console.print(f"episode {st.episode}: track {st.track_seed}  lap {lap}  progress "
                          f"{st.laps_done:.2f} laps  mean speed {st.mean_speed * 3.6:.0f} km/h  "
                          f"end: {st.termination}")
    finally:
        if writer:
            writer.close()
    return 0


def run_play_screen(args: argparse.Namespace) -> int:
    """`play --source screen`; returns 1 when no episode completed (0 asked for none)."""
    from ..play_screen import play_screen

    if args.video:
        raise ValueError("--video records the sim's own view; for --source screen record the "
                         "screen itself (e.g. ffmpeg -f x11grab)")
    options = screen_session(
        args, checkpoint=args.checkpoint, policy=args.policy, episodes=args.episodes,
        device=args.device, max_steps=args.max_steps, track_seed=args.track_seed,
        torch_threads=args.torch_threads)

    def print_json(report: Any) -> None:
        print(json.dumps(report.as_dict(), allow_nan=False), flush=True)

    reports = play_screen(options, log=lambda line: console.print(line, markup=False,
                                                                  highlight=False),
                          on_episode=print_json if args.json else None)
    return 0 if reports or args.episodes == 0 else 1
