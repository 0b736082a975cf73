"""`import_folder`: a folder of frames plus a CSV of controls becomes one dataset episode.

The layout is the one europilot and most hand-made driving logs use: image files, and a CSV
with one row per image holding the image's file name, a timestamp, the steering and the
pedals. Row t's controls are the action taken on frame t, so n rows give n frames and n - 1
steps (the last row's controls have no frame after them). Imported episodes have no reward:
rewards are NaN, and the last step is marked truncated.
"""

from __future__ import annotations

import csv
import math
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .writer import DatasetWriter, EpisodeSummary

FIELDS = ("image", "timestamp", "steer", "accel", "brake")
CANDIDATES = {
    "image": ("image", "img", "frame", "file", "filename", "path", "image_path"),
    "timestamp": ("timestamp", "time", "t", "stamp", "time_s"),
    "steer": ("steer", "steering", "steering_angle", "wheel", "wheel-axis"),
    "accel": ("accel", "throttle", "gas", "acceleration"),
    "brake": ("brake", "braking"),
}
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".webp", ".tif", ".tiff")
# europilot names frames <id>_YYYY_MM_DD_HH_MM_SS_cc.jpg (cc = hundredths of a second)
_STAMP_RE = re.compile(r"(\d{4})_(\d{2})_(\d{2})_(\d{2})_(\d{2})_(\d{2})_(\d{2})")


@dataclass(frozen=True)
class Column:
    """A CSV column, optionally with the raw range [lo, hi] mapped onto the control's range.

    lo > hi inverts the axis (a pedal that reads high when released).
    """

    name: str
    lo: float | None = None
    hi: float | None = None

    @classmethod
    def parse(cls, text: str) -> Column:
        parts = text.rsplit(":", 2) if text.count(":") >= 2 else [text]
        if len(parts) == 3:
            try:
                lo, hi = float(parts[1]), float(parts[2])
            except ValueError:
                return cls(text)
            if lo == hi:
                raise ValueError(f"column range {text!r}: lo and hi must differ")
            return cls(parts[0], lo, hi)
        return cls(text)


PRESETS: dict[str, dict[str, Column]] = {
    "europilot": {
        "image": Column("img"),
        "steer": Column("wheel-axis", -32768, 32767),
        "accel": Column("gas", 0, 65535),
        "brake": Column("brake", 0, 65535),
    },
}


def parse_mapping(spec: str | Mapping[str, str | Column] | None = None,
                  preset: str | None = None) -> dict[str, Column]:
    """``"steer=wheel-axis:-32768:32767,accel=gas"`` (or a dict) over an optional preset."""
    out: dict[str, Column] = {}
    if preset is not None:
        if preset not in PRESETS:
            raise ValueError(f"unknown preset {preset!r}; choose one of {sorted(PRESETS)}")
        out.update(PRESETS[preset])
    if isinstance(spec, str):
        items: dict[str, str | Column] = {}
        for part in filter(None, (p.strip() for p in spec.split(","))):
            if "=" not in part:
                raise ValueError(f"mapping entry {part!r}: write FIELD=COLUMN[:LO:HI]")
            key, _, value = part.partition("=")
            items[key.strip()] = value.strip()
        spec = items
    for key, value in (spec or {}).items():
        if key not in FIELDS:
            raise ValueError(f"mapping field {key!r}: fields are {', '.join(FIELDS)}")
        out[key] = value if isinstance(value, Column) else Column.parse(value)
    return out


def _detect(header: list[str], mapping: dict[str, Column]) -> dict[str, Column]:
    lower = {h.lower(): h for h in header}
    found = dict(mapping)
    for key in FIELDS:
        if key not in found:
            name = next((lower[c] for c in CANDIDATES[key] if c in lower), None)
            if name is not None:
                found[key] = Column(name)
    for key, col in found.items():
        if col.name not in header:
            raise ValueError(f"the CSV has no column {col.name!r} (for {key}); its columns are "
                             f"{', '.join(header)}")
    if "steer" not in found:
        raise ValueError("no steering column found; name it with --map steer=COLUMN "
                         f"(the CSV's columns: {', '.join(header)})")
    return found


def _number(value: str, row: int, column: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"CSV row {row}: column {column!r} holds {value!r}, not a number") from None


def _control(values: list[float], col: Column, key: str) -> np.ndarray:
    v = np.asarray(values, np.float64)
    low, high = (-1.0, 1.0) if key == "steer" else (0.0, 1.0)
    if col.lo is not None:
        v = low + (high - low) * (v - col.lo) / (col.hi - col.lo)
        return np.clip(v, low, high)
    if v.size and (v.min() < low - 1e-6 or v.max() > high + 1e-6):
        raise ValueError(
            f"column {col.name!r} ({key}) holds {v.min():g} to {v.max():g}, outside "
            f"[{low:g}, {high:g}]; give its raw range, e.g. --map {key}={col.name}:LO:HI")
    return np.clip(v, low, high)


def _timestamp(value: str, row: int, column: str) -> float:
    try:
        return float(value)
    except ValueError:
        pass
    try:
        return datetime.fromisoformat(value.strip()).timestamp()
    except ValueError:
        raise ValueError(f"CSV row {row}: timestamp {value!r} in {column!r} is neither seconds "
                         "nor an ISO 8601 date") from None


def _stamp_from_name(name: str) -> float | None:
    m = _STAMP_RE.search(Path(name).stem)
    if not m:
        return None
    y, mo, d, h, mi, s, cs = (int(g) for g in m.groups())
    return datetime(y, mo, d, h, mi, s).timestamp() + cs / 100.0


def _load_frame(path: Path, row: int, size: int, raw: bool) -> tuple[np.ndarray, Any]:
    if not path.is_file():
        raise FileNotFoundError(f"CSV row {row}: image {path} does not exist")
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"CSV row {row}: {path} is not an image OpenCV can read")
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    frame = cv2.resize(gray, (size, size), interpolation=cv2.INTER_AREA)
    return frame, (cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB) if raw else None)


def import_folder(images_dir: str | os.PathLike, csv_path: str | os.PathLike,
                  mapping: str | Mapping[str, str | Column] | None = None, *,
                  out: str | os.PathLike, preset: str | None = None, force: bool = False,
                  raw: bool = False, size: int = 128, stack: int = 4, fps: float = 10.0,
                  on_row: Callable[[int, int], None] | None = None) -> EpisodeSummary:
    """Imports one folder + CSV as one episode of the dataset `out` (created or appended to).

    Columns are found by `mapping` (FIELD=COLUMN[:LO:HI], over an optional `preset` such as
    "europilot"), else by common names. Without an image column, the folder's images sorted
    by name are taken row by row; without a timestamp column, the time in a europilot-style
    file name, else ``row / fps``. Numeric CSV columns not mapped are kept as info columns.
    Frames are converted to gray and resized to `size` × `size` (INTER_AREA); `raw` keeps
    the colour images as they are.
    """
    images_dir, csv_path = Path(images_dir), Path(csv_path)
    if not images_dir.is_dir():
        raise FileNotFoundError(f"images folder {images_dir} does not exist")
    if not csv_path.is_file():
        raise FileNotFoundError(f"CSV file {csv_path} does not exist")
    with open(csv_path, newline="") as f:
        reader = csv.DictReader(f)
        header = [h.strip() for h in reader.fieldnames or []]
        reader.fieldnames = header
        rows = list(reader)
    if len(rows) < 2:
        raise ValueError(f"{csv_path}: at least 2 rows are needed (one step), found {len(rows)}")
    cols = _detect(header, parse_mapping(mapping, preset))
    if "image" in cols:
        names = [r[cols["image"].name].strip() for r in rows]
    else:
        names = sorted(p.name for p in images_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if len(names) != len(rows):
            raise ValueError(f"no image column in {csv_path}, and {images_dir} holds {len(names)} "
                             f"images for {len(rows)} rows; name the column with --map image=COL")
    controls = np.zeros((len(rows), 3), np.float32)
    for j, key in enumerate(("steer", "accel", "brake")):
        if key in cols:
            c = cols[key]
            values = [_number(r[c.name], i + 2, c.name) for i, r in enumerate(rows)]
            controls[:, j] = _control(values, c, key)
    if "timestamp" in cols:
        c = cols["timestamp"]
        stamps = [_timestamp(r[c.name], i + 2, c.name) for i, r in enumerate(rows)]
    else:
        from_names = [_stamp_from_name(n) for n in names]
        stamps = (from_names if None not in from_names
                  else [i / fps for i in range(len(rows))])
    used = {c.name for c in cols.values()}
    extras = [h for h in header if h not in used and all(_is_number(r[h]) for r in rows)]

    def info(i: int) -> dict[str, Any]:
        return {"row": i, "image": names[i], **{h: float(rows[i][h]) for h in extras}}

    writer = DatasetWriter(
        out, source="import", frame_shape=(size, size), stack=stack, force=force,
        preprocessing={"color": "gray (OpenCV BGR2GRAY)", "resize": f"{size}x{size} INTER_AREA",
                       "raw": "RGB at the image's own size" if raw else None},
        rewards=None, extra={"import": {
            "csv": csv_path.name, "columns": {k: vars(c) for k, c in cols.items()},
            "timestamps": "column" if "timestamp" in cols else "file names or row / fps"}})
    with writer:
        n = len(rows)
        frame, rgb = _load_frame(images_dir / names[0], 2, size, raw)
        writer.begin_episode(frame, info(0), raw=rgb, timestamp=stamps[0],
                             meta={"images_dir": str(images_dir), "csv": str(csv_path)})
        for i in range(1, n):
            frame, rgb = _load_frame(images_dir / names[i], i + 2, size, raw)
            writer.add_step(controls[i - 1], math.nan, False, i == n - 1, frame, info(i),
                            raw=rgb, timestamp=stamps[i])
            if on_row:
                on_row(i + 1, n)
        return writer.end_episode()


def _is_number(value: str | None) -> bool:
    try:
        float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False
    return True
