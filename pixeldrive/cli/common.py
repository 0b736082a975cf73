"""Helpers shared by the command modules."""

from __future__ import annotations

import argparse

from rich.console import Console

console = Console(stderr=True, soft_wrap=True, highlight=False)


def track_arg(value: str) -> int | str:
    """A track seed (int) or a named track."""
    return int(value) if value.lstrip("-").isdigit() else value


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
