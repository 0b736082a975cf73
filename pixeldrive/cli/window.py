"""`pixeldrive window`: the built-in sim as a game in an X11 window, for the screen agent."""

from __future__ import annotations

import argparse

from ..sim import CAMERAS, DIFFICULTIES
from .common import CAMERA_HELP, DIFFICULTY_HELP, console, track_arg

WINDOW_EPILOG = """\
examples:
  pixeldrive window
      a 640x480 chase view titled "pixeldrive"; drive it with the arrow keys, Esc restarts
  pixeldrive window --size 800x600 --camera driver --truth-log truth.jsonl --max-seconds 60
      log the car's true speed, angle, track position and held keys as JSON lines
  Xvfb :99 -screen 0 1024x768x24 &  DISPLAY=:99 pixeldrive window &
  DISPLAY=:99 pixeldrive play --source screen --game pixeldrive --policy random
      the same headless: a virtual display, the window on it, an agent driving it
  pixeldrive window --list
      the titles and screen regions of the windows capture can see (to write a game profile)

truth log rows: {"event": "tick", "t", "sim_time", "speed" (m/s), "angle" (rad, + = pointing
left of the track), "heading", "x", "y", "track_pos" (+1 left edge, -1 right edge), "progress",
"lap", "distance", "off_track", "keys" (held: left/right/accel/brake), "steer", "accel",
"brake", "resets", "frames"}, one per physics step, plus "start", "reset" and "stop" events.
"""


def _size(text: str) -> tuple[int, int]:
    from ..window import parse_size

    try:
        return parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "window", help="show the built-in sim in a window and drive it with the keyboard",
        description="Open the built-in racing sim in a real X11 window that advances in real "
        "time and reads the keyboard, like any game. The screen agent (`pixeldrive play "
        "--source screen --game pixeldrive`) finds it by its title, captures its pixels and "
        "drives it through a virtual keyboard or gamepad; --truth-log records what the car "
        "really did, which no screen agent can see.", epilog=WINDOW_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--title", default="pixeldrive",
                   help="window title, which capture matches (default: pixeldrive)")
    p.add_argument("--size", type=_size, default=(640, 480), metavar="WxH",
                   help="client area in pixels (default: 640x480)")
    p.add_argument("--position", type=int, nargs=2, default=(0, 0), metavar=("X", "Y"),
                   help="where the window opens on the screen (default: 0 0)")
    p.add_argument("--camera", choices=CAMERAS, default="chase",
                   help=f"{CAMERA_HELP} (default: chase)")
    p.add_argument("--track-seed", type=track_arg, default=0,
                   help="track seed (int) or a named track: circle, oval, classic (default: 0)")
    p.add_argument("--difficulty", choices=DIFFICULTIES, default="normal",
                   help=f"{DIFFICULTY_HELP} (default: normal)")
    p.add_argument("--fps", type=float, default=30.0,
                   help="frames drawn per second (default: 30); the physics rate is separate")
    p.add_argument("--physics-hz", type=float, default=50.0,
                   help="physics steps per second of real time, each reading the keys "
                   "(default: 50, the 0.02 s step Race-v0 trains with)")
    p.add_argument("--keys", nargs=4, metavar=("LEFT", "RIGHT", "ACCEL", "BRAKE"),
                   default=("Left", "Right", "Up", "Down"),
                   help="X keysym names of the driving keys (default: the arrow keys)")
    p.add_argument("--reset-key", default="Escape",
                   help="key that puts the car back on the grid (default: Escape)")
    p.add_argument("--truth-log", metavar="PATH",
                   help="write the ground truth as JSON lines to PATH ('-' for stdout)")
    p.add_argument("--max-seconds", type=float, metavar="S", help="close after S seconds")
    p.add_argument("--list", action="store_true",
                   help="print the titled windows on the display (title and region) and exit")
    p.set_defaults(func=run_window)


def run_window(args: argparse.Namespace) -> int:
    from rich.markup import escape

    from pixeldrive.capture import CaptureError

    try:
        if args.list:
            return _list_windows()
        from ..window import SimWindow, WindowConfig

        cfg = WindowConfig(
            title=args.title, size=args.size, position=tuple(args.position), camera=args.camera,
            track_seed=args.track_seed, difficulty=args.difficulty, fps=args.fps,
            physics_hz=args.physics_hz, keys=dict(zip(("left", "right", "accel", "brake"),
                                                      args.keys, strict=True)),
            reset_key=args.reset_key, truth_log=args.truth_log, max_seconds=args.max_seconds)
        reason = SimWindow(cfg).run()
    except CaptureError as exc:
        console.print(f"[red]error:[/red] {escape(str(exc))}")
        return 2
    return 0 if reason in ("closed", "max_seconds", "signal") else 1


def _list_windows() -> int:
    from pixeldrive.capture import list_windows, require_display

    display = require_display()
    windows = list_windows(display)
    if not windows:
        console.print(f"no viewable windows with a title on display {display}")
    for w in windows:
        print(f"{str(w.region):>20}  {w.title}")
    return 0
