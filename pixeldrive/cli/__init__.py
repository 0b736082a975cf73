"""The `pixeldrive` command: parses arguments and dispatches; the work lives in the modules.

Each command group lives in its own module here with an `add_parser(subparsers)` function
that registers its sub-commands; `COMMANDS` lists them in the order `--help` shows.
"""

from __future__ import annotations

import argparse
import importlib

from rich.markup import escape

from pixeldrive.capture import CaptureError

from .. import __version__
from .common import console

COMMANDS = ["sim", "train", "tune", "play", "record", "data", "window"]

EPILOG = """\
first steps:
  pixeldrive sim --controller expert --episodes 1 --video out.mp4
      drive the built-in sim with the scripted expert and write a video
  pixeldrive train --source sim
      train the default pixel agent on the built-in sim (a run folder under runs/)

every command has its own --help, e.g. `pixeldrive sim --help`.
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pixeldrive",
        description="A driving agent that sees only pixels and acts only through a controller: "
        "train it in the built-in racing sim, then let it drive any game on the screen.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"pixeldrive {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        console.print("[yellow]interrupted[/yellow]")
        return 130
    except (ValueError, OSError, RuntimeError, ImportError, CaptureError) as exc:
        console.print("[red]error:[/red]", escape(str(exc)))
        return 2
