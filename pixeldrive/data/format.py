"""The on-disk layout of a frame dataset: names, manifest, info columns and stack indices.

A dataset is a folder::

    DIR/manifest.json                  what the frames are and where they came from (JSON)
    DIR/episodes/episode_000000.h5     one HDF5 file per finished episode
    DIR/episodes/.episode_000001.h5.partial   an episode being written (never read)

Every episode file holds ``observations`` (n + 1 frames: the reset frame, then one per step),
``actions`` (n, 3) = steer, accel, brake, ``rewards``, ``terminations``, ``truncations``
(n each), ``timestamps`` (n + 1), optionally ``action_index`` (n) and ``raw`` (n + 1 colour
frames), and an ``infos`` group with one column per numeric info field (n + 1 rows). See
docs/datasets.md for the full description; nothing here needs pixeldrive to be read.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "pixeldrive-frames"
EPISODE_FORMAT = "pixeldrive-episode"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
EPISODES = "episodes"
LOCK = ".lock"
RAW_FRAME_BYTES = 128 * 128  # an uncompressed 128×128 gray frame, the yardstick of bytes/frame
ACTION_NAMES = ("steer", "accel", "brake")
COMPRESSION = "gzip"
COMPRESSION_LEVEL = 1  # within 6 % of level 6 in size at 3× its write speed (docs/datasets.md)
CHUNK_BYTES = 512 * 1024  # under HDF5's default 1 MiB chunk cache, so a read never thrashes it

_EPISODE_RE = re.compile(r"^episode_(\d{6,})\.h5$")


class DatasetError(RuntimeError):
    """A dataset or one of its episode files cannot be read as one."""


class CorruptEpisodeError(DatasetError):
    """An episode file is truncated, corrupt or inconsistent; the message names it."""

    def __init__(self, index: int, path: Path, reason: str) -> None:
        super().__init__(f"episode {index} ({path}): {reason}")
        self.index, self.path, self.reason = index, path, reason


def episode_name(index: int) -> str:
    return f"episode_{index:06d}.h5"


def partial_name(index: int) -> str:
    return f".{episode_name(index)}.partial"


def episode_files(root: Path) -> list[tuple[int, Path]]:
    """The finished episode files of a dataset, in episode order."""
    folder = root / EPISODES
    if not folder.is_dir():
        return []
    found = []
    for entry in os.scandir(folder):
        m = _EPISODE_RE.match(entry.name)
        if m:
            found.append((int(m.group(1)), Path(entry.path)))
    return sorted(found)


def partial_files(root: Path) -> list[Path]:
    folder = root / EPISODES
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.name.endswith(".h5.partial"))


def chunk_rows(frame_shape: Sequence[int]) -> int:
    return int(min(64, max(1, CHUNK_BYTES // max(1, math.prod(frame_shape)))))


def utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


# -- manifest -------------------------------------------------------------------------------------
def build_manifest(*, source: str, frame_shape: tuple[int, int], stack: int,
                   preprocessing: Mapping[str, Any] | None = None,
                   game_profile: str | None = None, env_spec: Mapping[str, Any] | None = None,
                   discrete: Mapping[str, Any] | None = None, rewards: str | None = None,
                   extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    from .. import __version__

    h, w = (int(v) for v in frame_shape)
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "created": utc_now(),
        "pixeldrive_version": __version__,
        "source": source,
        "game_profile": game_profile,
        "frames": {"height": h, "width": w, "dtype": "uint8", "color": "gray", "stack": stack,
                   "compression": COMPRESSION, "compression_level": COMPRESSION_LEVEL},
        "preprocessing": dict(preprocessing or {}),
        "observation_space": {"shape": [stack, h, w], "dtype": "uint8", "low": 0, "high": 255},
        "actions": {"names": list(ACTION_NAMES), "low": [-1.0, 0.0, 0.0],
                    "high": [1.0, 1.0, 1.0], "discrete": dict(discrete) if discrete else None},
        "rewards": rewards,
        "env_spec": dict(env_spec) if env_spec else None,
        "layout": "episodes/episode_NNNNNN.h5, one HDF5 file per episode (docs/datasets.md)",
        **dict(extra or {}),
    }


def read_manifest(root: Path) -> dict[str, Any]:
    path = root / MANIFEST
    if not root.exists():
        raise FileNotFoundError(f"dataset {root} does not exist")
    if not path.is_file():
        raise FileNotFoundError(f"{root} is not a pixeldrive dataset: it has no {MANIFEST}")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path}: unreadable manifest ({exc})") from exc
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise DatasetError(f"{path}: not a {FORMAT} manifest")
    if int(manifest.get("format_version", 0)) > FORMAT_VERSION:
        raise DatasetError(f"{path}: format version {manifest['format_version']} is newer than "
                           f"this pixeldrive reads ({FORMAT_VERSION}); upgrade pixeldrive")
    return manifest


def spec_dict(spec: Any) -> dict[str, Any] | None:
    """A gymnasium EnvSpec as a JSON object; kwargs that JSON cannot hold are written as text."""
    if spec is None:
        return None
    try:
        return json.loads(spec.to_json())
    except (TypeError, ValueError):
        kwargs = {k: jsonable(v) for k, v in (spec.kwargs or {}).items()}
        return {"id": spec.id, "entry_point": str(spec.entry_point), "kwargs": kwargs}


# -- info columns ---------------------------------------------------------------------------------
def jsonable(value: Any) -> Any:
    """A JSON-safe copy: numpy scalars and arrays become Python values, anything else text."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        return value if not isinstance(value, float) or math.isfinite(value) else str(value)
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return str(value)


def _numeric_kind(value: Any) -> str | None:
    if isinstance(value, (bool, np.bool_)):
        return "bool"
    if isinstance(value, (int, np.integer)):
        return "int"
    if isinstance(value, (float, np.floating)):
        return "float"
    return None


def encode_infos(infos: Sequence[Mapping[str, Any]]) -> tuple[dict[str, np.ndarray], dict]:
    """Numeric scalar fields as columns; every other field as a log of (row, value) changes.

    The change log keeps strings, lists and None (``termination``, ``lap_times``) exactly and
    costs a few bytes, since such fields change rarely within an episode.
    """
    keys: dict[str, None] = {}
    for info in infos:
        keys.update(dict.fromkeys(info))
    columns: dict[str, np.ndarray] = {}
    changes: dict[str, list] = {}
    for key in keys:
        values = [info.get(key) for info in infos]
        kinds = {_numeric_kind(v) for v in values}
        if None not in kinds:
            dtype = np.bool_ if kinds == {"bool"} else np.int64 if kinds <= {"int"} else np.float64
            columns[key] = np.asarray(values, dtype=dtype)
            continue
        log, last = [], object()
        for row, v in enumerate(values):
            v = jsonable(v)
            if v != last or row == 0:
                log.append([row, v])
                last = v
        changes[key] = log
    return columns, changes


def decode_changes(changes: Mapping[str, list], rows: int) -> dict[str, list]:
    """The per-row values of every change-logged field."""
    out = {}
    for key, log in changes.items():
        values: list = [None] * rows
        for i, (row, v) in enumerate(log):
            end = log[i + 1][0] if i + 1 < len(log) else rows
            for r in range(int(row), min(int(end), rows)):
                values[r] = v
        out[key] = values
    return out


def stack_indices(n_frames: int, stack: int) -> np.ndarray:
    """(n_frames, stack) frame indices of every observation, oldest first.

    The first frame stands in for the frames before it, as the env does at reset, so the
    observation k steps in is ``frames[max(k - stack + 1, 0) : k + 1]`` padded at the front.
    """
    k = np.arange(n_frames)[:, None] + np.arange(-stack + 1, 1)[None, :]
    return np.maximum(k, 0)
