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
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise DatasetError(f"{path}: unreadable manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise DatasetError(f"{path}: not a {FORMAT} manifest")
    manifest.setdefault("format_version", 0)
    manifest_int({"m": manifest}, path, "m", "format_version", low=0)
    for key, high in (("height", 1 << 16), ("width", 1 << 16), ("stack", 64)):
        manifest_int(manifest, path, "frames", key, high=high)
    if manifest["format_version"] > FORMAT_VERSION:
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


# -- episode attributes ---------------------------------------------------------------------------
ATTRS_DIGEST = "attrs_sha256"  # the episode file attribute that checksums all the others


def attrs_digest(file_attrs: Mapping[str, Any], infos_attrs: Mapping[str, Any]) -> str:
    """The SHA-256 of an episode file's attributes (the file's and its `infos` group's, all
    but this digest itself), over a canonical JSON text of them: HDF5 checksums the columns
    only, so without it an edited `total_reward` or `meta` would pass as written."""
    import hashlib

    def canonical(attrs: Mapping[str, Any]) -> dict[str, Any]:
        return {str(k): jsonable(v.decode() if isinstance(v, bytes) else v)
                for k, v in attrs.items() if k != ATTRS_DIGEST}

    text = json.dumps({"file": canonical(file_attrs), "infos": canonical(infos_attrs)},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def attribute_problems(file_attrs: Mapping[str, Any], infos_attrs: Mapping[str, Any],
                       index: int, rewards: np.ndarray, steps: int) -> list[str]:
    """What an episode's attributes get wrong: the checksum over them, and every one that can
    be worked out again from the columns (`steps`, `total_reward`, `episode`) or parsed
    (`meta`, the info change log)."""
    problems = []
    recorded = file_attrs.get(ATTRS_DIGEST)
    if recorded is None:
        pass  # written before attributes were checksummed: the checks below still run
    elif str(recorded.decode() if isinstance(recorded, bytes) else recorded) != attrs_digest(
            file_attrs, infos_attrs):
        problems.append(f"its attributes do not match their SHA-256 ({ATTRS_DIGEST}): "
                        "one was edited or damaged")
    if int(file_attrs.get("episode", -1)) != index:
        problems.append(f"attribute `episode` is {file_attrs.get('episode')!r}, but the file "
                        f"is episode {index}")
    if int(file_attrs.get("steps", -1)) != steps:
        problems.append(f"attribute `steps` is {file_attrs.get('steps')!r}, but the episode "
                        f"has {steps} steps")
    total = float(np.sum(rewards)) if steps else 0.0
    try:
        recorded_total = float(file_attrs.get("total_reward", math.nan))
    except (TypeError, ValueError):
        recorded_total = math.nan
    both_nan = math.isnan(recorded_total) and math.isnan(total)  # imported without rewards
    if not both_nan and not math.isclose(recorded_total, total, rel_tol=1e-9, abs_tol=1e-6):
        problems.append(f"attribute `total_reward` is {recorded_total!r}, but its rewards sum "
                        f"to {total!r}")
    for where, attrs, name in (("attribute", file_attrs, "meta"),
                               ("infos attribute", infos_attrs, "changes"),
                               ("infos attribute", infos_attrs, "keys")):
        if name in attrs:
            try:
                json.loads(attrs[name])
            except (TypeError, ValueError, RecursionError):
                problems.append(f"{where} `{name}` is not valid JSON")
    return problems


def manifest_int(manifest: Mapping[str, Any], path: Path, section: str, key: str,
                 low: int = 1, high: int = 1 << 16) -> int:
    """A whole-number manifest field, or a DatasetError naming the file and the field."""
    part = manifest.get(section)
    value = part.get(key) if isinstance(part, Mapping) else None
    if not (isinstance(value, int) and not isinstance(value, bool) and low <= value <= high):
        field = key if section == "m" else f"{section}.{key}"
        raise DatasetError(f"{path}: field `{field}` is {value!r}, expected a whole "
                           f"number from {low} to {high}; the manifest was edited or damaged")
    return value
