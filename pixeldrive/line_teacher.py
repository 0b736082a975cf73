"""`LineTeacher`: labels frames of any drive with what a reference driver did where the frame
was taken, corrected back onto that driver's line.

A game's own robot is the best driver at hand, but it cannot be asked about a state it did
not drive itself, and DAgger needs exactly those answers: where the student drifted to. The
robot's recorded drives are a visual map of its line, one frame per place, seen from the
line. A student's frame is registered against that map: the reference frame, and the
sideways offset and yaw of the flat-road warp (the one `ViewShift` draws, row r moved by
yaw + offset * (r - horizon) / (height - horizon)), that together make the reference look
most like it. The label is then

- steer: the reference's steer there, plus a correction back to the line, as the Stanley
  controller steers: `steer_per_yaw * yaw` for the heading, `steer_per_offset * offset`
  (scaled by `offset_speed_kmh / speed`: the faster the car, the less steer a sideways error
  needs) for the position; positive steer turns right, and a picture moved right means the
  line lies to the right;
- pedals: throttle or brake towards `speed_scale` times the reference's speed there (read off
  the HUD of both drives), so a student learns the reference's braking points at a pace it can
  hold.

Every setting is a field of `LineTeacherConfig`, a game profile's `line_teacher:` section.
Registration runs on frames shrunk to `match_width` pixels wide: the masked sum of squared
differences against every reference frame for every (offset, yaw) of the grid is two matrix
products, so a frame costs milliseconds against the frames near its last match and a fraction
of a second against the whole track (every `relocate_every` steps, and at an episode's start).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .agents.augment import ViewShift, flat_road_shifts


class LineTeacherConfig(BaseModel):
    """How to register frames against a reference drive and label them (a profile's
    `line_teacher:` section)."""

    model_config = ConfigDict(extra="forbid")

    # the flat-road warp: the horizon as a fraction of the height; the grid of offsets (the
    # bottom row's shift) and yaws (every row's shift) tried, as fractions of the width
    horizon_row: float = Field(0.5, ge=0.0, lt=1.0)
    max_offset: float = Field(0.6, ge=0.0, le=1.0)
    offsets: int = Field(25, ge=1, le=101)
    max_yaw: float = Field(0.16, ge=0.0, le=0.5)
    yaws: int = Field(17, ge=1, le=201)
    # rows above this fraction of the height are left out of the comparison (sky)
    top_row: float = Field(0.3, ge=0.0, lt=1.0)
    match_width: int = Field(64, ge=16, le=256)  # frames are compared at this width
    # tracking: the frames from `window_back` before to `window_ahead` after where the car
    # should be (the last match moved on by the car's speed over the reference's) are searched
    # every step; the whole track every `relocate_every` steps, where a match `jump_margin` (a
    # fraction of the cost) better than the window's moves the tracker
    window_back: int = Field(3, ge=0)
    window_ahead: int = Field(4, ge=1)
    relocate_every: int = Field(10, ge=1)
    jump_margin: float = Field(0.4, ge=0.0, lt=1.0)
    # the steer: the reference's, plus the Stanley-like corrections back to its line
    steer_per_yaw: float = Field(3.8, ge=0.0)
    steer_per_offset: float = Field(0.6, ge=0.0)
    offset_speed_kmh: float = Field(72.0, gt=0.0)  # the offset gain holds at this speed
    max_offset_boost: float = Field(3.0, ge=1.0)  # the slower car's offset gain, at most ×
    # the pedals: towards speed_scale × the reference's speed at the matched place
    speed_scale: float = Field(0.6, gt=0.0, le=2.0)
    max_speed_kmh: float | None = Field(None, gt=0.0)
    min_speed_kmh: float = Field(30.0, ge=0.0)  # the target never drops below this
    cruise_accel: float = Field(0.5, ge=0.0, le=1.0)  # throttle at the target speed
    accel_span_kmh: float = Field(20.0, gt=0.0)  # full throttle this far below the target
    brake_deadband_kmh: float = Field(10.0, ge=0.0)  # no brake until this far above it
    brake_span_kmh: float = Field(30.0, gt=0.0)  # then full brake this much further
    # where the car has gone somewhere the reference never drove (a run-off area, the grass
    # beyond the verge), no place matches and a label would be a guess: an episode is cut
    # where the median match cost over `lost_steps` steps first rises above `lost_cost`
    # (None: never cut)
    lost_cost: float | None = Field(None, gt=0.0)
    lost_steps: int = Field(30, ge=1)


@dataclass(frozen=True)
class ReferenceDrive:
    """One track's reference: frames (N, H, W) uint8 in the order driven, the driver's controls
    (N, 3) on each, its HUD speed (N,) km/h (NaN where unread), and where each recorded
    episode starts (`starts`, ascending, beginning with 0)."""

    frames: np.ndarray
    actions: np.ndarray
    speeds: np.ndarray
    starts: tuple[int, ...] = (0,)

    def __post_init__(self) -> None:
        n = len(self.frames)
        if self.frames.ndim != 3 or n == 0:
            raise ValueError(f"reference frames must be (N, H, W) with N > 0, got "
                             f"{self.frames.shape}")
        if self.actions.shape != (n, 3) or self.speeds.shape != (n,):
            raise ValueError(f"a reference needs one action (3) and one speed per frame: "
                             f"{n} frames, actions {self.actions.shape}, speeds "
                             f"{self.speeds.shape}")
        if not self.starts or self.starts[0] != 0 or list(self.starts) != sorted(self.starts):
            raise ValueError(f"reference episode starts must ascend from 0, got {self.starts}")


@dataclass(frozen=True)
class Match:
    """Where a frame was registered: the reference frame `index`, the offset and yaw (fractions
    of the width) that warp it onto the frame, and the registration's mean squared error."""

    index: int
    offset: float
    yaw: float
    cost: float


class LineTeacher:
    """Registers the frames of a drive against a `ReferenceDrive` and labels them.

    `label_episode(frames, speeds)` labels one episode's frames in order (the tracker follows
    the car along the reference); `match(frame)` registers one frame against the whole track.
    """

    def __init__(self, reference: ReferenceDrive, config: LineTeacherConfig | None = None,
                 static: np.ndarray | None = None) -> None:
        self.cfg = cfg = config or LineTeacherConfig()
        self.reference = reference
        h, w = reference.frames.shape[1:]
        self.width = cfg.match_width
        self.height = max(1, round(h * cfg.match_width / w))
        if static is None:
            static = ViewShift.static_pixels(reference.frames[:: max(1, len(reference.frames)
                                                                    // 500)])
        small_static = cv2.resize(static.astype(np.uint8), (self.width, self.height),
                                  interpolation=cv2.INTER_NEAREST).astype(bool)
        self.offsets = np.linspace(-cfg.max_offset, cfg.max_offset, cfg.offsets)
        self.yaws = np.linspace(-cfg.max_yaw, cfg.max_yaw, cfg.yaws)
        o, y = np.meshgrid(self.offsets, self.yaws, indexing="ij")  # (offsets, yaws)
        self._grid_o, self._grid_y = o.ravel(), y.ravel()
        shifts = flat_road_shifts(cfg.horizon_row, self._grid_o * self.width,
                                  self._grid_y * self.width, self.height)  # (G, H) px
        self._top = int(cfg.top_row * self.height)
        rows = np.arange(self._top, self.height)
        cols = np.arange(self.width, dtype=np.float32)
        # the frame is warped back by each grid shift: out(r, c) = frame(r, c + shift(r))
        self._map_x = (cols[None, None, :] + shifts[:, rows, None]).astype(np.float32)
        self._map_y = np.repeat(rows.astype(np.float32)[:, None], self.width, axis=1)
        src = np.rint(self._map_x).astype(np.intp)
        inside = (src >= 0) & (src < self.width)
        src_static = small_static[rows[None, :, None], np.clip(src, 0, self.width - 1)]
        mask = inside & ~src_static & ~small_static[rows][None]
        self._mask = mask.reshape(len(mask), -1).astype(np.float32)  # (G, P)
        self._count = np.maximum(self._mask.sum(axis=1), 1.0)
        ref = np.stack([self._prepare(f) for f in reference.frames])  # (N, P)
        self._ref, self._ref_sq = ref, ref * ref
        ends = list(reference.starts[1:]) + [len(ref)]
        self._episode_end = np.repeat(np.asarray(ends), np.diff([*reference.starts, len(ref)]))
        self._episode_start = np.repeat(np.asarray(reference.starts),
                                        np.diff([*reference.starts, len(ref)]))

    def _small(self, frame: np.ndarray) -> np.ndarray:
        """The frame shrunk to the matching size, in [0, 1]."""
        small = cv2.resize(frame, (self.width, self.height), interpolation=cv2.INTER_AREA)
        return small.astype(np.float32) / 255.0

    def _prepare(self, frame: np.ndarray) -> np.ndarray:
        """The frame shrunk, below `top_row`, flattened: a reference row of the comparison."""
        return self._small(frame)[self._top:].ravel()

    def _warps(self, frame: np.ndarray) -> np.ndarray:
        """(G, P): the frame warped back by every grid (offset, yaw)."""
        small = self._small(frame)
        out = np.empty((len(self._map_x), self._map_y.size), np.float32)
        for g in range(len(self._map_x)):
            out[g] = cv2.remap(small, self._map_x[g], self._map_y, cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE).ravel()
        return out

    def _costs(self, warps: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """(G, K) masked mean squared error of every warp against every candidate frame."""
        m = self._mask
        mw = m * warps
        own = (mw * warps).sum(axis=1, keepdims=True)
        sq = own - 2.0 * mw @ self._ref[candidates].T + m @ self._ref_sq[candidates].T
        return np.maximum(sq, 0.0) / self._count[:, None]  # ≥ 0: the expansion rounds below

    def _best(self, warps: np.ndarray, candidates: np.ndarray) -> Match:
        costs = self._costs(warps, candidates)
        g, k = np.unravel_index(int(np.argmin(costs)), costs.shape)
        grid = costs[:, k].reshape(len(self.offsets), len(self.yaws))
        i, j = np.unravel_index(g, grid.shape)
        offset = _refine(self.offsets, grid[:, j], i)
        yaw = _refine(self.yaws, grid[i, :], j)
        return Match(int(candidates[k]), offset, yaw, float(costs[g, k]))

    def match(self, frame: np.ndarray, near: int | None = None) -> Match:
        """Registers `frame` against the whole reference, or with `near` (a reference index)
        against the frames of the window around it, in the same recorded episode."""
        warps = self._warps(frame)
        if near is None:
            return self._best(warps, np.arange(len(self._ref)))
        return self._best(warps, self._window(near, near))

    def _window(self, k: int, centre: int) -> np.ndarray:
        """The reference frames from `window_back` before to `window_ahead` after `centre`,
        inside the recorded episode that holds frame k."""
        lo = max(int(self._episode_start[k]), centre - self.cfg.window_back)
        hi = min(int(self._episode_end[k]), centre + self.cfg.window_ahead + 1)
        return np.arange(lo, hi)

    def track(self, frames: Sequence[np.ndarray] | np.ndarray,
              speeds: Sequence[float | None] | None = None) -> list[Match]:
        """Registers an episode's frames in order: the whole track at the start and every
        `relocate_every` steps, otherwise the window around where the car should be now,
        the last match moved on by the car's speed over the reference's there (`speeds`, km/h
        per frame; without them, one reference frame a step)."""
        cfg = self.cfg
        out: list[Match] = []
        last: Match | None = None
        for t, frame in enumerate(frames):
            warps = self._warps(frame)
            if last is None:
                out.append(last := self._best(warps, np.arange(len(self._ref))))
                continue
            k = last.index
            expected = k + self._advance(k, None if speeds is None else speeds[t - 1])
            window = self._window(k, expected)
            m = self._best(warps, window) if len(window) >= 2 else None  # < 2: episode's end
            if m is None or t % cfg.relocate_every == 0:
                g = self._best(warps, np.arange(len(self._ref)))
                if m is None or g.cost < (1.0 - cfg.jump_margin) * m.cost:
                    m = g
            out.append(last := m)
        return out

    def _advance(self, k: int, speed_kmh: float | None) -> int:
        """Reference frames the car moves on in one step at `speed_kmh` from place k."""
        ref_speed = float(self.reference.speeds[k])
        if speed_kmh is None or not np.isfinite(speed_kmh) or not ref_speed > 1.0:
            return 1
        return int(round(min(3.0, max(0.0, float(speed_kmh) / ref_speed))))

    def label(self, m: Match, speed_kmh: float | None) -> np.ndarray:
        """(steer, accel, brake) for a frame registered as `m`, the car at `speed_kmh` (None:
        unread, taken as the target, so the pedals cruise)."""
        c = self.cfg
        ref = self.reference
        ref_speed = float(ref.speeds[m.index])
        target = c.speed_scale * (ref_speed if np.isfinite(ref_speed) else c.min_speed_kmh)
        target = max(target, c.min_speed_kmh)
        if c.max_speed_kmh is not None:
            target = min(target, c.max_speed_kmh)
        speed = target if speed_kmh is None or not np.isfinite(speed_kmh) else float(speed_kmh)
        boost = min(c.max_offset_boost, c.offset_speed_kmh / max(speed, 1e-6))
        steer = (float(ref.actions[m.index, 0]) + c.steer_per_yaw * m.yaw
                 + c.steer_per_offset * boost * m.offset)
        err = target - speed
        brake = float(np.clip((-err - c.brake_deadband_kmh) / c.brake_span_kmh, 0.0, 1.0))
        accel = 0.0 if brake > 0 else float(np.clip(c.cruise_accel + err / c.accel_span_kmh,
                                                    0.0, 1.0))
        return np.array([np.clip(steer, -1.0, 1.0), accel, brake], np.float32)

    def label_episode(self, frames: Sequence[np.ndarray] | np.ndarray,
                      speeds: Sequence[float | None]) -> tuple[np.ndarray, list[Match]]:
        """(N, 3) labels for an episode's frames, in order, and their matches."""
        if len(speeds) != len(frames):
            raise ValueError(f"one speed per frame: {len(frames)} frames, {len(speeds)} speeds")
        matches = self.track(frames, speeds)
        return np.stack([self.label(m, s) for m, s in zip(matches, speeds, strict=True)]), matches


def _refine(values: np.ndarray, costs: np.ndarray, i: int) -> float:
    """The minimum of the parabola through the grid's best cost and its two neighbours (the
    grid value itself at an edge or where the costs do not curve upwards)."""
    if len(values) < 3 or i == 0 or i == len(values) - 1:
        return float(values[i])
    a, b, c = costs[i - 1], costs[i], costs[i + 1]
    curve = a - 2 * b + c
    if curve <= 0:
        return float(values[i])
    step = values[1] - values[0]
    return float(values[i] + 0.5 * step * (a - c) / curve)


def matched_steps(costs: Sequence[float], lost_cost: float | None,
                  lost_steps: int) -> tuple[int, int]:
    """The steps of an episode to keep, `(start, stop)`: all of them, or those from where the
    teacher found the car to where it lost it. Found: the first step at or below `lost_cost`
    in the first window of `lost_steps` steps whose median is at or below it (a car on a grid
    slot the reference never started from is found once it pulls away); lost: the first step
    above it in the next window whose median is above it (a few badly matched frames, a shadow
    or a car passing, do not cut). An episode shorter than `lost_steps` is judged whole;
    (0, 0) where the car was never found."""
    c = np.asarray(costs, np.float64)
    n = len(c)
    if lost_cost is None or n == 0:
        return 0, n
    if n < lost_steps:
        return (0, 0) if np.median(c) > lost_cost else (0, n)
    lost = np.median(np.lib.stride_tricks.sliding_window_view(c, lost_steps), axis=1) > lost_cost
    if lost.all():
        return 0, 0
    found = int(np.argmin(lost))
    start = found + int(np.argmax(c[found:] <= lost_cost))
    later = np.flatnonzero(lost[start:])
    if not len(later):
        return start, n
    at = start + int(later[0])
    return start, at + int(np.argmax(c[at:] > lost_cost))
