"""`Dataset`: opens a frame dataset, lists and loads its episodes, iterates steps, verifies it.

Every read goes through HDF5's fletcher32 checksums, so a flipped bit is an error, not a
silently wrong frame; a truncated or corrupt file raises `CorruptEpisodeError` naming the file
and the episode, and the episodes before it stay readable.
"""

from __future__ import annotations

import copy
import json
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import h5py
import numpy as np

from .format import (
    EPISODE_FORMAT,
    FORMAT_VERSION,
    MANIFEST,
    CorruptEpisodeError,
    attribute_problems,
    decode_changes,
    episode_files,
    partial_files,
    read_manifest,
    stack_indices,
)

_STEP_COLUMNS = ("actions", "rewards", "terminations", "truncations")


class Step(NamedTuple):
    """One transition; `obs` and `next_obs` are rebuilt stacks (stack, H, W)."""

    obs: np.ndarray
    action: np.ndarray
    reward: float
    next_obs: np.ndarray
    terminated: bool
    truncated: bool
    episode: int
    t: int


@dataclass
class Episode:
    """One episode in memory: n steps, n + 1 frames (the reset frame first)."""

    index: int
    path: Path
    frames: np.ndarray  # (n + 1, H, W) uint8
    actions: np.ndarray  # (n, 3) float32: steer, accel, brake
    rewards: np.ndarray  # (n,) float64
    terminations: np.ndarray  # (n,) bool
    truncations: np.ndarray  # (n,) bool
    timestamps: np.ndarray  # (n + 1,) float64, seconds since the epoch (or as imported)
    info_columns: dict[str, np.ndarray]  # numeric info fields, (n + 1,) each
    info_changes: dict[str, list]  # other info fields: [[row, value], ...]
    info_keys: list[str] = field(default_factory=list)  # the source's order of info fields
    action_index: np.ndarray | None = None  # (n,) int32 where a discrete action space was used
    raw: np.ndarray | None = None  # (n + 1, h, w, 3) uint8 colour frames, when asked and stored
    seed: int | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    _other: dict[str, list] | None = field(default=None, repr=False)

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def total_reward(self) -> float:
        return float(self.rewards.sum())

    def observation(self, k: int, stack: int = 4) -> np.ndarray:
        """The stacked observation after k steps (k = 0: the reset observation)."""
        lo = max(k - stack + 1, 0)
        obs = self.frames[lo: k + 1]
        if len(obs) < stack:
            obs = np.concatenate([np.repeat(obs[:1], stack - len(obs), axis=0), obs])
        return obs

    def info(self, k: int) -> dict[str, Any]:
        """The info dict after k steps, as the source returned it."""
        if self._other is None:
            # the timestamps, not the frames: an episode loaded with frames=False has none
            self._other = decode_changes(self.info_changes, len(self.timestamps))
        out: dict[str, Any] = {key: col[k].item() for key, col in self.info_columns.items()}
        for key, values in self._other.items():
            out[key] = copy.deepcopy(values[k])
        order = {key: i for i, key in enumerate(self.info_keys)}
        return dict(sorted(out.items(), key=lambda kv: order.get(kv[0], len(order))))

    def transitions(self, stack: int = 4) -> Iterator[Step]:
        idx = stack_indices(len(self.frames), stack)
        for t in range(self.steps):
            yield Step(self.frames[idx[t]], self.actions[t], float(self.rewards[t]),
                       self.frames[idx[t + 1]], bool(self.terminations[t]),
                       bool(self.truncations[t]), self.index, t)


@dataclass(frozen=True)
class EpisodeInfo:
    """What an episode file's header says, read without loading its frames."""

    index: int
    path: Path
    steps: int
    total_reward: float
    has_raw: bool
    size_bytes: int  # the whole file
    frame_bytes: int  # the stored (compressed) gray frames alone


@dataclass
class VerifyReport:
    episodes: int = 0  # read to the end
    clean: int = 0  # read to the end without a problem
    steps: int = 0
    frames: int = 0
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def _read(index: int, path: Path, fn: Callable[[h5py.File], Any]) -> Any:
    """Runs fn on the open file, turning every HDF5 failure into a named CorruptEpisodeError."""
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != EPISODE_FORMAT:
                raise CorruptEpisodeError(index, path, "not a pixeldrive episode file")
            if int(f.attrs.get("format_version", 0)) > FORMAT_VERSION:
                raise CorruptEpisodeError(index, path, "written by a newer pixeldrive")
            return fn(f)
    except CorruptEpisodeError:
        raise
    except FileNotFoundError as exc:
        raise CorruptEpisodeError(index, path, "the file has disappeared") from exc
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
        detail = str(exc).strip() or type(exc).__name__
        if "truncated file" in detail:
            reason = f"the file is truncated ({detail})"
        elif "filter returned failure" in detail:
            reason = f"corrupt data: a checksum or decompression check failed ({detail})"
        else:
            reason = f"truncated or corrupt ({detail})"
        raise CorruptEpisodeError(index, path, reason) from exc


def _load(f: h5py.File, index: int, path: Path, raw: bool, frames: bool) -> Episode:
    n = int(f.attrs["steps"])
    obs = f["observations"][()] if frames else np.empty((0,), np.uint8)
    cols = {k: f[k][()] for k in (*_STEP_COLUMNS, "timestamps")}
    group = f["infos"]
    infos = {k: group[k][()] for k in group}
    ep = Episode(
        index=index, path=path, frames=obs, actions=cols["actions"], rewards=cols["rewards"],
        terminations=cols["terminations"], truncations=cols["truncations"],
        timestamps=cols["timestamps"], info_columns=infos,
        info_changes=json.loads(group.attrs.get("changes", "{}")),
        info_keys=json.loads(group.attrs.get("keys", "[]")),
        action_index=f["action_index"][()] if "action_index" in f else None,
        raw=f["raw"][()] if raw and "raw" in f else None,
        seed=None if int(f.attrs.get("seed", -1)) < 0 else int(f.attrs["seed"]),
        meta=json.loads(f.attrs.get("meta", "{}")))
    _check_shapes(ep, n, f, check_frames=frames)
    return ep


def _load_checked(f: h5py.File, index: int, path: Path) -> tuple[Episode, list[str]]:
    """Loads an episode and reads its raw colour frames a chunk at a time, for the checksums;
    returns it with what its attributes get wrong.

    Raw frames are read and dropped: a long colour episode does not fit in memory whole.
    """
    ep = _load(f, index, path, raw=False, frames=True)
    if "raw" in f:
        raw = f["raw"]
        rows = raw.chunks[0] if raw.chunks else 1
        for start in range(0, raw.shape[0], rows):
            raw[start: start + rows]
    where = f"episode {index} ({path})"
    return ep, [f"{where}: {p}" for p in attribute_problems(
        f.attrs, f["infos"].attrs, index, ep.rewards, ep.steps)]


def _check_shapes(ep: Episode, n: int, f: h5py.File, check_frames: bool) -> None:
    def bad(what: str) -> CorruptEpisodeError:
        return CorruptEpisodeError(ep.index, ep.path, f"inconsistent episode: {what}")

    frames = f["observations"].shape[0]
    if frames != n + 1 or (check_frames and len(ep.frames) != n + 1):
        raise bad(f"{frames} frames for {n} steps (expected {n + 1})")
    for name in _STEP_COLUMNS:
        if len(getattr(ep, name)) != n:
            raise bad(f"{name} has {len(getattr(ep, name))} rows, expected {n}")
    if ep.actions.shape[1:] != (3,):
        raise bad(f"actions of shape {ep.actions.shape}")
    if len(ep.timestamps) != n + 1 or any(len(c) != n + 1 for c in ep.info_columns.values()):
        raise bad("timestamps or info columns do not have one row per frame")
    if "raw" in f and f["raw"].shape[0] != n + 1:
        raise bad(f"{f['raw'].shape[0]} raw frames for {n} steps")
    if ep.action_index is not None and len(ep.action_index) != n:
        raise bad("action_index does not have one row per step")


class Dataset:
    """A frame dataset on disk; `len(ds)` episodes, `ds[i]` loads one, iterating loads each.

    Only finished episode files are seen; an episode still being written is invisible.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.root = Path(path)
        self.manifest = read_manifest(self.root)
        frames = self.manifest["frames"]  # read_manifest checked these
        self.frame_shape = (frames["height"], frames["width"])
        self.stack = frames["stack"]
        self.refresh()

    def refresh(self) -> None:
        """Looks again for episodes (another process may be appending)."""
        self._files = episode_files(self.root)
        self._infos: dict[int, EpisodeInfo] = {}

    @property
    def indices(self) -> list[int]:
        return [i for i, _ in self._files]

    @property
    def paths(self) -> list[Path]:
        return [p for _, p in self._files]

    def __len__(self) -> int:
        return len(self._files)

    def __repr__(self) -> str:
        return f"Dataset({str(self.root)!r}, episodes={len(self)}, source={self.source!r})"

    @property
    def source(self) -> str:
        return str(self.manifest.get("source"))

    def episode_info(self, i: int) -> EpisodeInfo:
        """The header of the i-th episode (position in the dataset, not its file number)."""
        if i not in self._infos:
            index, path = self._files[i]

            def header(f: h5py.File) -> EpisodeInfo:
                return EpisodeInfo(index, path, int(f.attrs["steps"]),
                                   float(f.attrs["total_reward"]), "raw" in f,
                                   path.stat().st_size,
                                   int(f["observations"].id.get_storage_size()))
            self._infos[i] = _read(index, path, header)
        return self._infos[i]

    def episode(self, i: int, raw: bool = False, frames: bool = True) -> Episode:
        """Loads the i-th episode; raw colour frames only when asked (they are large)."""
        index, path = self._files[i]
        return _read(index, path, lambda f: _load(f, index, path, raw, frames))

    def __getitem__(self, i: int) -> Episode:
        return self.episode(i)

    def __iter__(self) -> Iterator[Episode]:
        return self.episodes()

    def episodes(self, raw: bool = False, which: Sequence[int] | None = None
                 ) -> Iterator[Episode]:
        for i in range(len(self)) if which is None else which:
            yield self.episode(i, raw=raw)

    def iter_frames(self) -> Iterator[np.ndarray]:
        """Every episode's frames, (n + 1, H, W) each, in order: the fastest way through."""
        for index, path in self._files:
            yield _read(index, path, lambda f: f["observations"][()])

    def iter_steps(self, stack: int | None = None) -> Iterator[Step]:
        """Every transition of every episode, with stacks rebuilt from the stored frames."""
        for ep in self.episodes():
            yield from ep.transitions(stack or self.stack)

    @property
    def total_steps(self) -> int:
        return sum(self.episode_info(i).steps for i in range(len(self)))

    @property
    def size_bytes(self) -> int:
        return sum(os.path.getsize(p) for p in self.paths) + os.path.getsize(
            self.root / MANIFEST)

    def bytes_per_frame(self) -> float:
        """Stored bytes of one gray frame, on average (16,384 uncompressed at 128×128)."""
        infos = [self.episode_info(i) for i in range(len(self))]
        frames = sum(e.steps + 1 for e in infos)
        return sum(e.frame_bytes for e in infos) / max(1, frames)

    def read_speed(self, max_frames: int = 20_000) -> float:
        """Frames per second of sequential reading, over up to `max_frames` frames."""
        t, n = time.perf_counter(), 0
        for frames in self.iter_frames():
            n += len(frames)
            if n >= max_frames:
                break
        return n / max(time.perf_counter() - t, 1e-9)

    def verify(self, on_episode: Callable[[int, int], None] | None = None) -> VerifyReport:
        """Reads every byte of every episode and checks the structure; never raises for data.

        `on_episode(done, total)` reports progress.
        """
        report = VerifyReport()
        total = len(self._files)
        for k, (index, path) in enumerate(self._files):
            try:
                ep, problems = _read(index, path,
                                     lambda f, i=index, p=path: _load_checked(f, i, p))
                problems += _semantic_problems(ep, self.frame_shape)
                report.problems.extend(problems)
                report.clean += not problems
                report.episodes += 1
                report.steps += ep.steps
                report.frames += len(ep.frames)
            except CorruptEpisodeError as exc:
                report.problems.append(str(exc))
            if on_episode:
                on_episode(k + 1, total)
        for p in partial_files(self.root):
            report.warnings.append(f"{p}: an episode left incomplete by an interrupted recording "
                                   "(ignored; the next recording into this dataset removes it)")
        numbers = self.indices
        if numbers and numbers != list(range(numbers[0], numbers[0] + len(numbers))):
            report.warnings.append("episode numbers have gaps (episode files were removed)")
        return report


def _semantic_problems(ep: Episode, frame_shape: tuple[int, int]) -> list[str]:
    where = f"episode {ep.index} ({ep.path})"
    problems = []
    if ep.frames.shape[1:] != frame_shape:
        problems.append(f"{where}: frames of {ep.frames.shape[1:]}, but {MANIFEST} says "
                        f"{frame_shape} (frames.height, frames.width)")
    if not np.all(np.isfinite(ep.actions)):
        problems.append(f"{where}: actions contain NaN or inf")
    elif ep.steps and (np.any(ep.actions < [-1, 0, 0]) or np.any(ep.actions > 1)):
        problems.append(f"{where}: actions outside [-1, 1] × [0, 1] × [0, 1]")
    ends = ep.terminations | ep.truncations
    if ep.steps and (not ends[-1] or ends[:-1].any()):
        problems.append(f"{where}: the episode must end, and only end, at its last step")
    return problems
