"""Files written so that a crash, even `kill -9`, never leaves half of one: atomic text files,
and the JSON-lines logs whose last line a hard kill may have torn."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any


def fsync_dir(path: Path) -> None:
    """Flush a folder's entries (a rename into it) to disk, where the platform allows it."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_text(path: Path, text: str) -> None:
    """Write `text` to `path` through a temporary file and a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)


def _jsonl_lines(path: Path) -> Iterator[tuple[str, Any]]:
    """Each line of a JSON-lines file with its parsed value, up to the first that does not
    parse: a torn last line after a hard kill. A missing file has none."""
    if not path.exists():
        return
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            return
        yield line, row


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """The rows of a JSON-lines log (`episodes.jsonl`, `evals.jsonl`), a torn last line left
    out; none for a missing file."""
    return [row for _, row in _jsonl_lines(Path(path))]


def truncate_jsonl(path: Path, keep: Callable[[dict], bool]) -> None:
    """Drop a torn last line (after kill -9) and the rows `keep` refuses (those past the
    checkpoint being resumed); the kept lines stay byte for byte."""
    path = Path(path)
    if not path.exists():
        return
    kept = [line for line, row in _jsonl_lines(path) if keep(row)]
    atomic_write_text(path, "".join(line + "\n" for line in kept))
