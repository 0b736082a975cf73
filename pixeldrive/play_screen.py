"""`pixeldrive play --source screen`: a policy drives a game on the screen through Screen-v0.

The policy is a checkpoint trained in the sim (loaded unchanged: Screen-v0 has Race-v0's
spaces), a random driver (to check a profile end to end), or nobody (`keyboard-passthrough`:
you drive, the loop only watches and measures). `--headless` runs everything on a private
virtual display and, for a profile with a `launch` section, starts the game there.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .cli.common import threads_arg
from .games import GameProfile, load_profile

POLICIES = ("checkpoint", "random", "keyboard-passthrough")
ACTUATORS = ("xtest", "uinput", "vjoy", "vgamepad", "null")
_STATUS_EVERY = 2.0  # seconds between status lines


@dataclass
class EpisodeReport:
    episode: int
    steps: int
    seconds: float
    total_reward: float
    mean_hz: float | None
    loop_p50_ms: float | None
    loop_p99_ms: float | None
    overruns: int
    termination: str | None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def add_screen_arguments(parser: argparse.ArgumentParser) -> None:
    """The options `play --source screen` adds to the `play` command."""
    g = parser.add_argument_group(
        "screen (--source screen)",
        "drive a game on the screen; its profile (configs/games/NAME.yaml) says which window "
        "to capture, which keys or gamepad to use and how to restart a race")
    g.add_argument("--game", default="pixeldrive",
                   help="a shipped profile (pixeldrive, torcs) or a profile YAML file")
    g.add_argument("--policy", choices=POLICIES, default=None,
                   help="checkpoint (default when --checkpoint is given), random (default "
                   "otherwise: checks capture, keys and resets end to end) or "
                   "keyboard-passthrough (you drive; the loop sends nothing and measures)")
    g.add_argument("--headless", action="store_true",
                   help="run on a private virtual display (Xvfb) and start the game there "
                   "when its profile can (the built-in window can)")
    g.add_argument("--actuator", choices=ACTUATORS, default=None,
                   help="override the profile's actuator (xtest keyboard, uinput/vjoy/vgamepad "
                   "virtual pads, null sends nothing)")
    g.add_argument("--title", help="capture this window title instead of the profile's")
    g.add_argument("--hz", type=float, help="control rate instead of the profile's control_hz")
    g.add_argument("--max-steps", type=int, help="steps per episode instead of the profile's")
    g.add_argument("--threads", "--torch-threads", dest="torch_threads", type=threads_arg, metavar="N",
                   default=1, help="torch CPU threads for the network (sim or screen); 1 keeps "
                   "its latency steady while the game or other runs use the other cores")


def run_play_screen(args: argparse.Namespace) -> int:
    """The `play --source screen` command; prints progress and returns the exit status."""
    from rich.markup import escape

    from pixeldrive.capture import CaptureError

    from .cli.common import console

    def log(line: str) -> None:
        console.print(line, markup=False, highlight=False)

    if getattr(args, "video", None):
        raise ValueError("--video records the sim's own view; for --source screen record the "
                         "screen itself (e.g. ffmpeg -f x11grab)")
    if args.episodes < 0:
        raise ValueError(f"--episodes must be 0 (until Ctrl-C) or more, got {args.episodes}")
    track = getattr(args, "track_seed", None)
    try:
        reports = play_screen(
            args.game, checkpoint=args.checkpoint, policy=args.policy, headless=args.headless,
            episodes=args.episodes, actuator=args.actuator, device=args.device,
            control_hz=args.hz, max_steps=args.max_steps, title=args.title,
            track_seed=track, torch_threads=args.torch_threads, log=log)
    except CaptureError as exc:
        console.print(f"[red]error:[/red] {escape(str(exc))}")
        return 2
    return 0 if reports or args.episodes == 0 else 1


@contextlib.contextmanager
def game_session(profile: GameProfile, headless: bool, title: str,
                 track_seed: int | str | None = None) -> Iterator[str | None]:
    """Yields the display to use: `$DISPLAY`, or a virtual one with the game started on it."""
    if not headless:
        yield None
        return
    from pixeldrive.capture import VirtualDisplay

    from .window import launch_window, parse_size, stop_process, wait_for_window

    launch = profile.launch
    if launch is None:
        raise ValueError(f"game {profile.name!r} has no `launch` section, so --headless cannot "
                         f"start it on a virtual display; start the game on a display yourself "
                         f"and run without --headless")
    size = (1024, 768)
    if launch.builtin and "--size" in launch.args[:-1]:
        w, h = parse_size(launch.args[launch.args.index("--size") + 1])
        size = (max(w, size[0]), max(h, size[1]))
    with VirtualDisplay(size=size) as display:
        if launch.builtin:
            extra = ["--track-seed", str(track_seed)] if track_seed is not None else []
            proc = launch_window([*launch.args, *extra], title, display.name, launch.timeout,
                                 match=profile.match)
        else:
            assert launch.command is not None
            proc = subprocess.Popen(launch.command, env={**os.environ, "DISPLAY": display.name},
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            try:
                wait_for_window(title, display.name, launch.timeout, profile.match, proc)
            except BaseException:
                stop_process(proc)
                raise
        try:
            yield display.name
        finally:
            stop_process(proc)


def _make_policy(kind: str, env: Any, agent: Any, seed: int = 0
                 ) -> Callable[[np.ndarray], Any]:
    if kind == "checkpoint":
        return lambda obs: agent.act(obs, explore=False)
    if kind == "random":
        rng = np.random.default_rng(seed)
        space = env.action_space
        # Hold each random action for a few steps: per-step noise only jitters in place.
        state = {"action": None, "left": 0}

        def random_policy(obs: np.ndarray) -> np.ndarray:
            if state["left"] <= 0:
                state["action"] = rng.uniform(space.low, space.high).astype(np.float32)
                state["left"] = int(rng.integers(3, 10))
            state["left"] -= 1
            return state["action"]
        return random_policy
    return lambda obs: np.zeros(3, np.float32)


def play_screen(game: str | GameProfile = "pixeldrive", *, checkpoint: str | None = None,
                policy: str | None = None, headless: bool = False, episodes: int = 1,
                actuator: str | None = None, device: str = "cpu",
                control_hz: float | None = None, max_steps: int | None = None,
                title: str | None = None, track_seed: int | str | None = None,
                torch_threads: int | None = 1,
                log: Callable[[str], Any] = print) -> list[EpisodeReport]:
    """Drive `game` with a policy for `episodes` episodes (0: until Ctrl-C).

    Every episode's report is logged and returned; Ctrl-C ends the run after putting the
    actuator in neutral, returning the episodes completed so far.
    """
    profile = game if isinstance(game, GameProfile) else load_profile(game)
    kind = policy or ("checkpoint" if checkpoint else "random")
    if kind == "checkpoint" and not checkpoint:
        raise ValueError("--policy checkpoint needs --checkpoint PATH (or `pretrained`)")
    if kind != "checkpoint" and checkpoint:
        raise ValueError(f"--checkpoint is only used with --policy checkpoint, not {kind}")
    if kind == "keyboard-passthrough":
        if headless:
            raise ValueError("--policy keyboard-passthrough needs you at the keyboard of the "
                             "game's display; it cannot run --headless")
        actuator = "null"
    size, stack, agent, discrete = 128, 4, None, None
    if kind == "checkpoint":
        import torch

        from .saved import load_agent

        if torch_threads:
            torch.set_num_threads(torch_threads)
        cfg, agent, path = load_agent(str(checkpoint), device)
        if cfg.env.obs_type != "pixels":
            raise ValueError(f"checkpoint {path} observes the sim's state vector; only a pixel "
                             f"agent can drive from the screen")
        size, stack = cfg.env.size, cfg.env.stack
        discrete = cfg.env.discrete if cfg.discrete else None
        log(f"agent: {cfg.algorithm} from {path}")
    window_title = title or profile.window
    with game_session(profile, headless, window_title or "", track_seed) as display:
        from .envs.screen import ScreenEnv
        from .envs.wrappers import DiscretizeControls

        screen = ScreenEnv(profile, title=title, display=display, actuator=actuator,
                           control_hz=control_hz, max_steps=max_steps, size=size, stack=stack)
        env: Any = screen
        if discrete is not None:
            env = DiscretizeControls(screen, discrete.steer, discrete.accel, discrete.brake)
        try:
            act = _make_policy(kind, env, agent)
            log(f"driving {profile.name} ({screen.capture!r}) with {kind} through "
                f"{screen.actuator!r} at {1 / screen.period:g} Hz; Ctrl-C stops")
            if kind == "keyboard-passthrough":
                log("drive with the keyboard in the game window; the loop only watches")
            return _run(env, screen, act, episodes, log)
        finally:
            env.close()


def _run(env: Any, screen: Any, act: Callable[[np.ndarray], Any], episodes: int,
         log: Callable[[str], Any]) -> list[EpisodeReport]:
    reports: list[EpisodeReport] = []
    episode = 0
    try:
        while episodes == 0 or episode < episodes:
            episode += 1
            obs, info = env.reset()
            start = last_status = time.monotonic()
            loops: list[float] = []
            total, steps, done = 0.0, 0, False
            while not done:
                obs, reward, terminated, truncated, info = env.step(act(obs))
                total += float(reward)
                steps += 1
                loops.append(info["loop_ms"])
                done = terminated or truncated
                now = time.monotonic()
                if now - last_status >= _STATUS_EVERY:
                    last_status = now
                    hz = info["achieved_hz"]
                    log(f"  episode {episode} step {steps}: {hz or 0:.1f} fps (target "
                        f"{info['target_hz']:g}), loop p50 {np.percentile(loops, 50):.1f} ms "
                        f"p99 {np.percentile(loops, 99):.1f} ms, capture "
                        f"{info['capture_ms']:.1f} ms, overruns {info['overruns']}, "
                        f"return {total:.1f}")
            report = EpisodeReport(
                episode, steps, time.monotonic() - start, total, info["achieved_hz"],
                float(np.percentile(loops, 50)), float(np.percentile(loops, 99)),
                info["overruns"], info["termination"])
            reports.append(report)
            why = f" ({info['error']})" if "error" in info else ""
            log(f"episode {episode}: {steps} steps in {report.seconds:.1f} s, return "
                f"{total:.1f}, {report.mean_hz or 0:.1f} fps, loop p50 {report.loop_p50_ms:.1f} "
                f"ms p99 {report.loop_p99_ms:.1f} ms, overruns {report.overruns}, end: "
                f"{report.termination}{why}")
            if report.termination in ("window_closed", "capture_failed"):
                break
    except KeyboardInterrupt:
        screen.actuator.neutral()
        log(f"interrupted after {len(reports)} complete episodes; controls released")
    return reports
