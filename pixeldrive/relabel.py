"""`relabel_dataset`: a screen dataset's frames labelled again by the `LineTeacher`, against a
reference dataset of the same game (its robot's drives), track by track.

The DAgger loop for a teacher that cannot be asked live: the student drives and records its
own frames (`record --controller agent`), then each frame gets the reference driver's
command at the place it shows, corrected back to that driver's line; the relabelled episodes
are written to another dataset (or appended to the training one), frames and everything else
as recorded, the controls replaced, and each step's `info` gaining the match (`line_index`,
`line_offset`, `line_yaw`, `line_cost`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .data import Dataset, DatasetWriter
from .data.reader import Episode
from .line_teacher import LineTeacher, LineTeacherConfig, ReferenceDrive, matched_steps
from .speed_bar import SpeedBarConfig, SpeedHold, paint_speed_bar


class RelabelError(ValueError):
    """A dataset that cannot be relabelled, with what to do about it."""


def _speeds(ep: Episode, n: int) -> np.ndarray:
    """The HUD's speed (km/h) on the first n frames of an episode; NaN where unread."""
    out = np.full(n, np.nan)
    for k in range(n):
        hud = ep.info(k).get("hud") or {}
        if isinstance(hud, dict) and hud.get("speed") is not None:
            out[k] = float(hud["speed"])
    return out


def reference_drive(dataset: Dataset, track: str) -> ReferenceDrive:
    """The episodes of `dataset` recorded on `track`, end to end, as one reference; only
    those episodes' frames are read."""
    on_track = []
    seen: set[str] = set()
    for i in range(len(dataset)):
        meta = dataset.episode(i, frames=False).meta
        seen.add(str(meta.get("track")))
        if meta.get("track") == track and dataset.episode_info(i).steps > 0:
            on_track.append(i)
    if not on_track:
        raise RelabelError(f"the reference {dataset.root} has no episode on track {track!r} "
                           f"(it has: {', '.join(sorted(seen)) or 'none'}); record the game's driver "
                           f"there first: pixeldrive record --source screen --controller game "
                           f"--track {track} --out {dataset.root}")
    frames, actions, speeds, starts = [], [], [], []
    n = 0
    for ep in dataset.episodes(which=on_track):
        starts.append(n)
        frames.append(ep.frames[:ep.steps])
        actions.append(ep.actions)
        speeds.append(_speeds(ep, ep.steps))
        n += ep.steps
    return ReferenceDrive(np.concatenate(frames), np.concatenate(actions).astype(np.float32),
                          np.concatenate(speeds), tuple(starts))


@dataclass
class RelabelSummary:
    episodes: int
    steps: int
    tracks: dict[str, int]
    median_cost: float
    # steps left out where the teacher had not found the car or had lost it (`lost_cost`),
    # and the episodes they were left out of
    lost_steps: int = 0
    lost_episodes: int = 0


def relabel_dataset(source: str | os.PathLike, reference: str | os.PathLike,
                    out: str | os.PathLike, config: LineTeacherConfig, *,
                    force: bool = False, speed_bar: SpeedBarConfig | None = None,
                    progress: Callable[[str], None] | None = None) -> RelabelSummary:
    """Writes every episode of `source`, its controls replaced by the line teacher's labels
    against `reference` on the episode's track, into `out` (created or appended to). With
    `speed_bar` (the game profile's), frames recorded without the bar get it drawn from the
    HUD speed each step recorded, as the env draws it live. Where `config.lost_cost` is set,
    an episode ends where the teacher lost the car (`matched_steps`): its last step kept is
    marked truncated, with `termination` "teacher_lost"; the steps before the teacher found
    the car (a grid slot the reference never started from) are left out, and so is an episode
    where it never found it."""
    src, ref = Dataset(source), Dataset(reference)
    for name, d in (("the dataset", src), ("the reference", ref)):
        if d.manifest.get("source") != "screen":
            raise RelabelError(f"{name} {d.root} holds {d.manifest.get('source')!r} frames; "
                               f"relabelling registers screen recordings of a game")
    games = src.manifest.get("game_profile"), ref.manifest.get("game_profile")
    if games[0] != games[1]:
        raise RelabelError(f"the dataset is of {games[0]!r} and the reference of {games[1]!r}; "
                           f"a reference must show the same game")
    if Path(out).resolve() == Path(source).resolve():
        raise RelabelError("--out must not be the dataset being relabelled (its controls are "
                           "read while the new ones are written); name another folder")
    # every episode's track, and a teacher for each, before anything is written: a dataset
    # that cannot be relabelled leaves `out` as it was
    episode_tracks = []
    for i in range(len(src)):
        track = src.episode(i, frames=False).meta.get("track")
        if track is None:
            raise RelabelError(f"episode {src.indices[i]} of {src.root} names no track (its "
                               f"meta has no 'track'); record with --track")
        episode_tracks.append(track)
    driven = [t for i, t in enumerate(episode_tracks) if src.episode_info(i).steps > 0]
    teachers = {t: LineTeacher(reference_drive(ref, t), config) for t in dict.fromkeys(driven)}
    m = src.manifest
    frames = m["frames"]
    tracks: dict[str, int] = {}
    costs: list[float] = []
    steps = episodes = lost_steps = lost_episodes = 0
    with DatasetWriter(out, source="screen", frame_shape=(frames["height"], frames["width"]),
                       stack=frames["stack"], force=force, preprocessing=m.get("preprocessing"),
                       game_profile=m.get("game_profile"), env_spec=m.get("env_spec"),
                       discrete=(m.get("actions") or {}).get("discrete"),
                       rewards=m.get("rewards")) as writer:
        for ep, track in zip(src.episodes(), episode_tracks, strict=True):
            if ep.steps == 0:
                continue
            speeds = _speeds(ep, ep.steps + 1)  # frame k's; the last has no step to label
            labels, matches = teachers[track].label_episode(ep.frames[:ep.steps],
                                                            list(speeds[:ep.steps]))
            start, stop = matched_steps([mt.cost for mt in matches], config.lost_cost,
                                        config.lost_steps)
            keep = stop - start
            if keep < ep.steps:
                lost_steps += ep.steps - keep
                lost_episodes += 1
            if keep > 0:
                _write(writer, ep, labels, matches, str(reference), speed_bar, speeds,
                       start, stop)
                costs.extend(mt.cost for mt in matches[start:stop])
                tracks[track] = tracks.get(track, 0) + keep
                steps += keep
                episodes += 1
            if progress:
                cut = (f" ({ep.steps - keep} left out where the teacher had not found the car "
                       f"or had lost it)" if keep < ep.steps else "")
                median = np.median([mt.cost for mt in (matches[start:stop] or matches)])
                progress(f"episode {ep.index} ({track}): {keep} steps relabelled{cut}, median "
                         f"match cost {median:.4f}")
    return RelabelSummary(episodes, steps, tracks, float(np.median(costs)) if costs else 0.0,
                          lost_steps, lost_episodes)


def _write(writer: DatasetWriter, ep: Episode, labels: np.ndarray, matches: list,
           reference: str, speed_bar: SpeedBarConfig | None, speeds: np.ndarray,
           start: int, stop: int) -> None:
    """Steps start..stop-1 of `ep` as an episode, with the labels and matches of those
    steps; an episode cut short ends truncated, its last `termination` "teacher_lost"."""
    meta: dict[str, Any] = {**ep.meta, "label": "line", "line_reference": reference}
    # frames recorded without the bar get it drawn, in order (the hold carries a reading on)
    draw = speed_bar is not None and not ep.meta.get("speed_bar")
    hold = SpeedHold()

    def frame(k: int) -> np.ndarray:
        if not draw:
            return ep.frames[k]
        return paint_speed_bar(np.array(ep.frames[k]), hold(speeds[k]), speed_bar)

    if draw:
        meta["speed_bar"] = speed_bar.model_dump(mode="json")
    if start > 0:
        meta["first_step"] = start  # the recording's steps before it were left out
    writer.begin_episode(frame(start), ep.info(start), timestamp=float(ep.timestamps[start]),
                         seed=ep.seed, meta=meta)
    cut = stop < ep.steps
    try:
        for t in range(start, stop):
            mt = matches[t]
            info = {**ep.info(t + 1), "line_index": mt.index, "line_offset": mt.offset,
                    "line_yaw": mt.yaw, "line_cost": mt.cost}
            last_of_cut = cut and t == stop - 1
            if last_of_cut:
                info["termination"] = "teacher_lost"
            # a termination can only be the recording's last step, which a cut never reaches
            writer.add_step(labels[t], float(ep.rewards[t]), bool(ep.terminations[t]),
                            bool(ep.truncations[t]) or last_of_cut, frame(t + 1), info,
                            timestamp=float(ep.timestamps[t + 1]))
        writer.end_episode()
    except BaseException:
        writer.abort_episode()
        raise
