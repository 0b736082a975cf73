"""Helpers shared by the command modules."""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from rich.console import Console

if TYPE_CHECKING:
    from rich.progress import Progress

console = Console(stderr=True, soft_wrap=True, highlight=False)


DIFFICULTY_HELP = "generated tracks: easy (no hairpins), normal (two or more) or hard (four or more)"
CAMERA_HELP = "chase (behind the car), driver (cockpit) or topdown"
SCREEN_HELP = ("drive a game on the screen; its profile (configs/games/NAME.yaml) says which "
               "window to capture, which keys or gamepad to use and how to restart a race")


def add_screen_arguments(group: argparse._ArgumentGroup) -> dict[str, Any]:
    """The options that say which game on the screen and how it is started and driven
    (`play` and `record` take them); returns their defaults by destination."""
    from pixeldrive.actuation import PROFILE_ACTUATORS

    actions = [
        group.add_argument("--game", default="pixeldrive",
                           help="a shipped profile (pixeldrive, torcs, torcs-chase) or a "
                           "profile YAML file"),
        group.add_argument("--headless", action="store_true",
                           help="run on a private virtual display (Xvfb) and start the game "
                           "there when its profile can (the built-in window can)"),
        group.add_argument("--actuator", choices=PROFILE_ACTUATORS, default=None,
                           help="override the profile's actuator (xtest keyboard, uinput/vjoy/"
                           "vgamepad virtual pads, null sends nothing)"),
        group.add_argument("--track", help="the track a --headless game races on (one it "
                           "ships, e.g. g-track-1 for torcs; default: the profile's)"),
        group.add_argument("--title", help="capture this window title instead of the "
                           "profile's"),
        group.add_argument("--hz", type=float, help="control rate instead of the profile's "
                           "control_hz"),
    ]
    return {a.dest: a.default for a in actions}


def screen_session(args: argparse.Namespace, **fields: Any) -> Any:
    """The `ScreenPlayOptions` of `add_screen_arguments`' options, with `fields` besides."""
    from ..play_screen import ScreenPlayOptions  # the screen's modules load only when used

    return ScreenPlayOptions(args.game, headless=args.headless, actuator=args.actuator,
                             control_hz=args.hz, title=args.title, track=args.track, **fields)


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends an option's default to its help, unless it has none to show (None, a flag's
    False) or the help already says what the default is: "default: d3qn (default: None)"
    teaches nothing."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default is None or action.default is False or "default" in text:
            return text
        return super()._get_help_string(action) or text


def track_arg(value: str) -> int | str:
    """A track seed (a whole number, 0 or more) or a named track, mirrored with `m`."""
    from ..sim.seeds import parse_seed_list

    try:
        parts = parse_seed_list(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if len(parts) != 1:
        raise argparse.ArgumentTypeError(f"expected one track (a seed such as 7, a name or "
                                         f"m7), got {len(parts)} in {value!r}")
    return parts[0]


def seed_list_arg(value: str) -> str:
    """A track seed list as a config writes it (`1000-1019`, `0,5,oval`, `m0-9`), checked."""
    from ..sim.seeds import parse_seed_list

    try:
        parse_seed_list(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def device_arg(value: str) -> str:
    """A torch device this build of torch can use (argparse type)."""
    from ..config import check_device

    try:
        return check_device(value, "device")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def workers_arg(value: str) -> int:
    """`--workers N`: a whole number of env actors, 0 or more (argparse type)."""
    try:
        n = int(value)
    except ValueError:
        n = -1
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number of env actors (1, 2, ...; "
                                         f"0 for one process), got {value!r}")
    return n


def set_arg(item: str) -> tuple[str, object]:
    """`--set FIELD=VALUE`: a dotted field name and its value read as YAML."""
    import re

    import yaml

    key, sep, raw = item.partition("=")
    key = key.strip()
    item = item if len(item) <= 80 else item[:77] + "..."  # echoed in errors
    if not sep:
        raise ValueError(f"--set expects FIELD=VALUE, got {item!r}")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", key):
        raise ValueError(f"--set {item}: {key!r} is not a field name; give a dotted field such "
                         "as replay_memory.memory_size (the fields: configs/*.yaml)")
    try:
        return key, yaml.safe_load(raw)
    except (yaml.YAMLError, RecursionError) as exc:
        from ..validation import yaml_problem

        detail = yaml_problem(exc) if isinstance(exc, yaml.YAMLError) else "nested too deeply"
        raise ValueError(f"--set {item}: the value is not valid YAML ({detail}); quote a "
                         "string, e.g. --set 'env.source=\"sim\"'") from None


def threads_arg(value: str) -> int:
    """A torch CPU thread count (argparse type)."""
    if not value.isdigit() or int(value) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of threads >= 1, got {value!r}")
    return int(value)


def set_threads(threads: int | None) -> None:
    """Limit torch to `threads` CPU threads (None: torch's own default, one per core)."""
    if threads:
        import torch

        torch.set_num_threads(threads)


def human_size(n: float) -> str:
    """A byte count for people: 512 B, 3.4 MiB."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GiB"


def progress_bar(what: str, live: bool | None = None, every_s: float = 30.0,
                 clock: Callable[[], float] = time.monotonic) -> Progress | LogProgress:
    """A step counter on stderr whose task takes a `status` field: a transient bar on a
    terminal; elsewhere, where a bar prints nothing, a line every `every_s` seconds."""
    if not (console.is_terminal if live is None else live):
        return LogProgress(what, every_s, clock)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    return Progress(TextColumn(f"[bold]{what}[/bold]"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[status]}"), console=console, transient=True)


class LogProgress:
    """The part of rich's `Progress` the commands use, for a log file or a pipe: a plain
    "what k / n | status" line once `every_s` seconds have passed since the last (or the
    start), so work that ends sooner prints nothing."""

    def __init__(self, what: str, every_s: float = 30.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.what, self.every_s, self.clock = what, every_s, clock
        self.tasks: list[dict] = []
        self._last = clock()

    def __enter__(self) -> LogProgress:
        self._last = self.clock()
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def add_task(self, description: str, total: float | None = None, **fields: object) -> int:
        self.tasks.append({"completed": 0, "total": total, **fields})
        return len(self.tasks) - 1

    def update(self, task: int, *, completed: float | None = None, total: float | None = None,
               advance: float | None = None, **fields: object) -> None:
        t = self.tasks[task]
        if total is not None:
            t["total"] = total
        if completed is not None:
            t["completed"] = completed
        if advance is not None:
            t["completed"] += advance
        t.update(fields)
        now = self.clock()
        if now - self._last >= self.every_s:
            self._last = now
            of = f" / {t['total']:,}" if t["total"] is not None else ""
            status = f" | {t['status']}" if t.get("status") else ""
            console.print(f"{self.what} {t['completed']:,}{of}{status}")

    def advance(self, task: int, advance: float = 1) -> None:
        self.update(task, advance=advance)


@contextlib.contextmanager
def ctrl_c_at_step_boundary() -> Iterator[Callable[[], None]]:
    """Ctrl-C stops long work at the next step, where stopping is clean; a second one at once.
    Yields the check to call between steps.

    A KeyboardInterrupt raised anywhere, say in a finalizer run by the garbage collector, can
    be swallowed there; a flag checked between steps cannot. The flag is the Trainer's
    `StopFlag`, which leaves signal handlers alone outside the main thread.
    """
    import signal

    from ..stopping import StopFlag

    with StopFlag((signal.SIGINT,)) as stop:
        def check() -> None:
            if stop.requested:
                raise KeyboardInterrupt

        yield check
