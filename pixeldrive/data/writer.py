"""`DatasetWriter`: appends episodes to a dataset, each written whole or not at all.

An episode is written to ``episodes/.episode_NNNNNN.h5.partial`` while it runs and renamed to
``episode_NNNNNN.h5`` when it ends, so a crash, a kill or Ctrl-C loses at most the episode in
progress: readers never look at partial files, and the next writer removes them.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from pixeldrive.actuation import ACTION_HIGH, ACTION_LOW

from ..fileio import atomic_write_text
from .format import (
    ATTRS_DIGEST,
    COMPRESSION,
    COMPRESSION_LEVEL,
    EPISODE_FORMAT,
    EPISODES,
    FORMAT_VERSION,
    LOCK,
    MANIFEST,
    attrs_digest,
    build_manifest,
    chunk_rows,
    encode_infos,
    episode_files,
    episode_name,
    jsonable,
    partial_files,
    partial_name,
    read_manifest,
    utc_now,
)

try:
    import fcntl
except ImportError:  # Windows: one writer per dataset is then the user's to ensure
    fcntl = None



@dataclass(frozen=True)
class EpisodeSummary:
    """One written episode."""

    index: int
    path: Path
    steps: int
    total_reward: float


class _FrameColumn:
    """Frames streamed to a chunked, compressed HDF5 dataset a chunk at a time."""

    def __init__(self, f: h5py.File, name: str, first: np.ndarray) -> None:
        self.rows = chunk_rows(first.shape)
        self._buf = np.empty((self.rows, *first.shape), np.uint8)
        self._n = 0
        self.shape = first.shape
        self.ds = f.create_dataset(
            name, shape=(0, *first.shape), maxshape=(None, *first.shape), dtype=np.uint8,
            chunks=(self.rows, *first.shape), compression=COMPRESSION,
            compression_opts=COMPRESSION_LEVEL, fletcher32=True)
        self.count = 0
        self.append(first)

    def append(self, frame: np.ndarray) -> None:
        if frame.shape != self.shape:
            raise ValueError(f"{self.ds.name.lstrip('/')} frame of shape {frame.shape} in an "
                             f"episode of {self.shape} frames")
        self._buf[self._n] = frame
        self._n += 1
        self.count += 1
        if self._n == self.rows:
            self.flush()

    def flush(self) -> None:
        if self._n:
            start = self.ds.shape[0]
            self.ds.resize(start + self._n, axis=0)
            self.ds[start:] = self._buf[: self._n]
            self._n = 0


def _small(f: h5py.Group, name: str, data: np.ndarray) -> None:
    # chunked (fletcher32 needs it) so that a flipped bit in any column is caught on read
    chunks = (max(1, min(len(data), 4096)), *data.shape[1:]) if data.ndim else None
    f.create_dataset(name, data=data, chunks=chunks, fletcher32=chunks is not None,
                     maxshape=(None, *data.shape[1:]) if data.ndim else None)


def _gray_frame(frame: Any, expected: tuple[int, int]) -> np.ndarray:
    a = np.asarray(frame)
    if a.dtype != np.uint8 or a.shape != expected:
        raise ValueError(f"a frame must be a {expected[0]}×{expected[1]} uint8 gray image, "
                         f"got {a.dtype} of shape {a.shape}")
    return a


class DatasetWriter:
    """Writes episodes into the dataset folder `path`, appending to what is there.

    Args:
        path: the dataset folder; created if missing. An existing dataset is appended to when
            its frames match (`frame_shape`, `stack`, `source`); otherwise, and to start again
            from nothing, pass `force=True`, which deletes its episodes first.
        source: where the frames come from, e.g. "sim", "screen", "import".
        frame_shape: (height, width) of the gray frames; stack: frames per observation.
        preprocessing, game_profile, env_spec, discrete, rewards, extra: manifest fields.

    Use as a context manager, or call `close()`; an episode still open then is discarded.
    One episode at a time: `begin_episode`, `add_step` for every step, `end_episode`.
    """

    def __init__(self, path: str | os.PathLike, *, source: str,
                 frame_shape: tuple[int, int] = (128, 128), stack: int = 4,
                 force: bool = False, preprocessing: Mapping[str, Any] | None = None,
                 game_profile: str | None = None, env_spec: Mapping[str, Any] | None = None,
                 discrete: Mapping[str, Any] | None = None, rewards: str | None = None,
                 extra: Mapping[str, Any] | None = None) -> None:
        self.root = Path(path)
        self.frame_shape = (int(frame_shape[0]), int(frame_shape[1]))
        self.stack = int(stack)
        manifest = build_manifest(
            source=source, frame_shape=self.frame_shape, stack=self.stack,
            preprocessing=preprocessing, game_profile=game_profile, env_spec=env_spec,
            discrete=discrete, rewards=rewards, extra=extra)
        if self.root.exists() and not self.root.is_dir():
            raise ValueError(f"{self.root} exists and is not a folder")
        has_manifest = (self.root / MANIFEST).is_file()
        if self.root.is_dir() and not has_manifest and not _only_our_leftovers(self.root):
            raise ValueError(f"{self.root} is not empty and not a pixeldrive dataset (no "
                             f"{MANIFEST}); choose a new or empty folder")
        (self.root / EPISODES).mkdir(parents=True, exist_ok=True)
        self._lock_fd = self._lock()
        has_manifest = (self.root / MANIFEST).is_file()  # again: another writer may have made it
        try:
            if has_manifest and force:
                self._clear()
            elif has_manifest:
                old = read_manifest(self.root)
                self._check_compatible(old, manifest)
                manifest = old
            for stale in partial_files(self.root):  # left by a killed writer; we hold the lock
                stale.unlink()
            if force or not has_manifest:
                atomic_write_text(self.root / MANIFEST, json.dumps(manifest, indent=2) + "\n")
        except BaseException:
            self._unlock()
            raise
        self.manifest = manifest
        existing = episode_files(self.root)
        self.existing_episodes = len(existing)
        self._next = existing[-1][0] + 1 if existing else 0
        self._file: h5py.File | None = None
        self._closed = False
        self.written: list[EpisodeSummary] = []

    # -- dataset-level ----------------------------------------------------------------------------
    def _lock(self) -> int | None:
        if fcntl is None:
            return None
        fd = os.open(self.root / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            raise RuntimeError(f"{self.root} is being written by another process") from exc
        return fd

    def _unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing the descriptor releases the flock
            self._lock_fd = None

    def _clear(self) -> None:
        for _, p in episode_files(self.root):
            p.unlink()
        (self.root / MANIFEST).unlink()

    @staticmethod
    def _check_compatible(old: Mapping[str, Any], new: Mapping[str, Any]) -> None:
        for what, a, b in (
            ("frame size", (old["frames"]["height"], old["frames"]["width"]),
             (new["frames"]["height"], new["frames"]["width"])),
            ("frame stack", old["frames"]["stack"], new["frames"]["stack"]),
            ("source", old.get("source"), new.get("source")),
            # another game (or another view of one) is another picture
            ("game profile", old.get("game_profile"), new.get("game_profile")),
        ):
            if a != b:
                raise ValueError(f"cannot append: the dataset's {what} is {a}, the new episodes' "
                                 f"{b}; use another folder, or force=True (--force) to replace it")

    def close(self) -> None:
        """Discards an episode still open and releases the dataset."""
        self.abort_episode()
        self._unlock()
        self._closed = True

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- episodes ---------------------------------------------------------------------------------
    def begin_episode(self, frame: np.ndarray, info: Mapping[str, Any] | None = None, *,
                      raw: np.ndarray | None = None, timestamp: float | None = None,
                      seed: int | None = None, meta: Mapping[str, Any] | None = None) -> int:
        """Starts an episode with its first (reset) frame; returns the episode's index."""
        if self._closed:
            raise RuntimeError("the dataset writer is closed")
        if self._file is not None:
            raise RuntimeError("begin_episode: the previous episode was not ended")
        frame = _gray_frame(frame, self.frame_shape)
        self._index = self._next
        self._tmp = self.root / EPISODES / partial_name(self._index)
        self._file = h5py.File(self._tmp, "w")
        try:
            self._frames = _FrameColumn(self._file, "observations", frame)
            self._raw = None if raw is None else _FrameColumn(self._file, "raw", _rgb(raw))
        except BaseException:
            self.abort_episode()
            raise
        self._seed, self._meta = seed, dict(meta or {})
        self._actions: list[np.ndarray] = []
        self._indices: list[int] = []
        self._rewards: list[float] = []
        self._terms: list[bool] = []
        self._truncs: list[bool] = []
        self._times = [time.time() if timestamp is None else float(timestamp)]
        self._infos = [dict(info or {})]
        return self._index

    def add_step(self, action: Any, reward: float, terminated: bool, truncated: bool,
                 frame: np.ndarray, info: Mapping[str, Any] | None = None, *,
                 raw: np.ndarray | None = None, timestamp: float | None = None,
                 action_index: int | None = None) -> None:
        """One step: the action taken, then what followed it (reward, flags, next frame)."""
        if self._file is None:
            raise RuntimeError("add_step called outside an episode (call begin_episode first)")
        a = np.asarray(action, np.float32).reshape(-1)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"an action is 3 finite numbers (steer, accel, brake), got {action!r}")
        if (raw is None) != (self._raw is None):
            raise ValueError("raw frames must be given at every step of an episode or at none")
        if self._actions and (action_index is None) != (not self._indices):
            raise ValueError("action_index must be given at every step of an episode or at none")
        self._frames.append(_gray_frame(frame, self.frame_shape))
        if raw is not None:
            self._raw.append(_rgb(raw))
        self._actions.append(np.clip(a, ACTION_LOW, ACTION_HIGH))
        if action_index is not None:
            self._indices.append(int(action_index))
        self._rewards.append(float(reward))
        self._terms.append(bool(terminated))
        self._truncs.append(bool(truncated))
        self._times.append(time.time() if timestamp is None else float(timestamp))
        self._infos.append(dict(info or {}))

    def end_episode(self) -> EpisodeSummary:
        """Writes the episode's columns, then renames the file into place.

        A last step with neither flag set is marked truncated: the recording stopped there.
        """
        if self._file is None:
            raise RuntimeError("end_episode called outside an episode")
        f, n = self._file, len(self._actions)
        try:
            self._frames.flush()
            if self._raw is not None:
                self._raw.flush()
            if n and not (self._terms[-1] or self._truncs[-1]):
                self._truncs[-1] = True
            _small(f, "actions", np.asarray(self._actions, np.float32).reshape(n, 3))
            if self._indices:
                _small(f, "action_index", np.asarray(self._indices, np.int32))
            _small(f, "rewards", np.asarray(self._rewards, np.float64))
            _small(f, "terminations", np.asarray(self._terms, np.bool_))
            _small(f, "truncations", np.asarray(self._truncs, np.bool_))
            _small(f, "timestamps", np.asarray(self._times, np.float64))
            columns, changes = encode_infos(self._infos)
            group = f.create_group("infos")
            for key, col in columns.items():
                _small(group, key, col)
            group.attrs["changes"] = json.dumps(changes)
            group.attrs["keys"] = json.dumps([*dict.fromkeys(k for i in self._infos for k in i)])
            total = float(np.sum(self._rewards)) if n else 0.0
            f.attrs.update({
                "format": EPISODE_FORMAT, "format_version": FORMAT_VERSION,
                "episode": self._index, "steps": n, "total_reward": total,
                "seed": -1 if self._seed is None else int(self._seed),
                "created": utc_now(), "meta": json.dumps(jsonable(self._meta)),
            })
            f.attrs[ATTRS_DIGEST] = attrs_digest(f.attrs, group.attrs)
            f.close()
            self._file = None
            _fsync_file(self._tmp)
            final = self.root / EPISODES / episode_name(self._index)
            os.replace(self._tmp, final)
            _fsync_dir(final.parent)
        except BaseException:
            self.abort_episode()
            raise
        self._next = self._index + 1
        summary = EpisodeSummary(self._index, final, n, total)
        self.written.append(summary)
        return summary

    def abort_episode(self) -> None:
        """Drops the episode in progress, if any."""
        if self._file is None:
            return
        with contextlib.suppress(Exception):
            self._file.close()
        self._file = None
        with contextlib.suppress(FileNotFoundError):
            self._tmp.unlink()


def _only_our_leftovers(root: Path) -> bool:
    """True for an empty folder, or one a writer stopped in before it wrote the manifest."""
    for entry in root.iterdir():
        if entry.name == LOCK:
            continue
        if entry.name == EPISODES and entry.is_dir() and not any(entry.iterdir()):
            continue
        return False
    return True


def _rgb(raw: Any) -> np.ndarray:
    a = np.asarray(raw)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"a raw frame must be an (H, W, 3) uint8 colour image, got {a.dtype} "
                         f"of shape {a.shape}")
    return a


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDWR)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(folder: Path) -> None:
    # makes the rename itself durable on POSIX; Windows cannot open folders for this
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
