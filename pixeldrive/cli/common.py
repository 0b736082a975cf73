"""Helpers shared by the command modules."""

from __future__ import annotations

from rich.console import Console

console = Console(stderr=True, soft_wrap=True, highlight=False)


def track_arg(value: str) -> int | str:
    """A track seed (int) or a named track."""
    return int(value) if value.lstrip("-").isdigit() else value
