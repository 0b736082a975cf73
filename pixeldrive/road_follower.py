"""`RoadFollower`: a scripted driver that sees only the picture (and the HUD's speed).

A teacher for imitation on games without a simulator's ground truth. Each frame:

1. a road mask over a band of rows below the horizon: low-saturation pixels of middling
   brightness (asphalt), which excludes grass, sand, coloured edge lines and curbs (saturated)
   and walls and shadows (dark), closed horizontally so the asphalt's texture leaves no holes,
   then cut by the edge lines (yellow or white stripes): gray run-off and pit aprons beyond
   them look like asphalt;
2. on each sample row, the run of road pixels around the road's centre found on the row
   below it (the picture's centre for the nearest row): its middle is the road's centre
   there, or, where the run is wider than the road's width prior or runs out of the picture
   beyond one edge line, half the prior's width from that line;
3. steering: a PD law on the lateral offset of the near rows' centre plus the heading, the
   far rows' centre minus the near rows';
4. speed: a target from how much the road bends between the near and far rows and how far up
   the picture the road stays visible, met with throttle or brake against the HUD's speed.

Every setting is a field of `RoadFollowerConfig`, which a game profile carries as its
`road_follower:` section, so another game is a profile edit. Rows and columns are fractions
of the frame, so the window's size does not matter.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator


class RoadFollowerConfig(BaseModel):
    """How the road looks and how to drive along it (a profile's `road_follower:` section)."""

    model_config = ConfigDict(extra="forbid")

    # the road mask: HSV (OpenCV: S and V 0-255) bounds of the asphalt
    max_saturation: int = Field(40, ge=0, le=255)
    min_value: int = Field(55, ge=0, le=255)
    max_value: int = Field(160, ge=0, le=255)
    # walls and gravel are textured, asphalt (blurred by motion and distance) is smooth: the
    # largest standard deviation of V in a `texture_px` square that still counts as road
    max_texture: float = Field(6.0, gt=0.0)
    texture_px: int = Field(7, ge=1, le=99)
    # the mask is smoothed by a majority vote over a box `smooth_px` wide and a third as high
    # (pixels of a 640-wide frame): specks of "road" on a wall and holes in the asphalt go
    smooth_px: int = Field(25, ge=1, le=199)
    # rows, as fractions of the frame's height from the top: the nearest and the farthest
    # sample row (the farthest just below the horizon), `rows` samples between them
    near_row: float = Field(0.72, gt=0.0, lt=1.0)
    far_row: float = Field(0.54, gt=0.0, lt=1.0)
    rows: int = Field(8, ge=2, le=64)
    near_rows: int = Field(3, ge=1)  # how many of the nearest samples make the "near" centre
    horizon_row: float = Field(0.5, gt=0.0, lt=1.0)  # the visible-length scan stops here
    min_run: float = Field(0.04, gt=0.0, le=1.0)  # narrower runs (fraction of width) are noise
    # edge lines, the road's true boundary (gray run-off and pit aprons beyond them look like
    # asphalt): yellow (OpenCV hue `line_hue`, saturated, bright) or white (gray and brighter
    # than `white_min_value`); they cut the road mask unsmoothed, widened by `line_px`
    edge_lines: bool = True
    line_hue: tuple[int, int] = (15, 40)
    line_min_saturation: int = Field(90, ge=0, le=255)
    line_min_value: int = Field(110, ge=0, le=255)
    white_min_value: int = Field(200, ge=0, le=255)
    line_px: int = Field(3, ge=1, le=49)
    # the road's width prior: on a flat road the width grows linearly below the horizon, so
    # width / frame width = road_spread * (row - horizon_row) (rows as fractions of the
    # height). A row bounded by edge lines on both sides measures it (an average at
    # `spread_rate` per row); a row with one edge line has its centre half the prior from it;
    # a row with none and wider than `width_slack` times the prior is cut to the prior around
    # the centre of the row below. None: no prior until one is measured.
    road_spread: float | None = Field(None, gt=0.0)
    spread_rate: float = Field(0.2, gt=0.0, le=1.0)
    width_slack: float = Field(1.3, ge=1.0)
    # steering: steer = kp * near offset + kh * (far - near) + kd * d(near offset)/step
    kp: float = Field(1.2, ge=0.0)
    kh: float = Field(1.5, ge=0.0)
    kd: float = Field(0.5, ge=0.0)
    # speed (km/h): from max_speed on a straight down to min_speed when the far centre is
    # `bend_slow` (fraction of half the width) off the near one or the road ends early
    max_speed: float = Field(130.0, gt=0.0)
    min_speed: float = Field(50.0, gt=0.0)
    bend_slow: float = Field(0.5, gt=0.0)
    short_view: float = Field(0.5, ge=0.0, le=1.0)  # visible length (0-1) below which: slow
    throttle_gain: float = Field(0.1, gt=0.0)  # throttle per km/h under the target
    brake_gain: float = Field(0.05, gt=0.0)  # brake per km/h over the target
    brake_margin: float = Field(5.0, ge=0.0)  # km/h over the target before braking
    unknown_speed_throttle: float = Field(0.5, ge=0.0, le=1.0)  # when the HUD reads nothing

    @model_validator(mode="after")
    def _order(self) -> RoadFollowerConfig:
        if self.min_value > self.max_value:
            raise ValueError(f"min_value: {self.min_value} is above max_value {self.max_value}")
        if self.far_row >= self.near_row:
            raise ValueError(f"far_row: {self.far_row} must be above (less than) near_row "
                             f"{self.near_row}")
        if self.horizon_row > self.far_row:
            raise ValueError(f"horizon_row: {self.horizon_row} must be at or above far_row "
                             f"{self.far_row}")
        if self.near_rows >= self.rows:
            raise ValueError(f"near_rows: {self.near_rows} must be fewer than rows {self.rows}")
        if self.line_hue[0] > self.line_hue[1]:
            raise ValueError(f"line_hue: {list(self.line_hue)} must be [low, high]")
        if self.min_speed > self.max_speed:
            raise ValueError(f"min_speed: {self.min_speed} is above max_speed {self.max_speed}")
        return self


def road_mask(frame: np.ndarray, cfg: RoadFollowerConfig) -> np.ndarray:
    """Boolean HxW mask of the pixels that look like asphalt in an RGB frame."""
    hsv = cv2.cvtColor(np.ascontiguousarray(frame[..., :3]), cv2.COLOR_RGB2HSV)
    s, v = hsv[..., 1], hsv[..., 2]
    mask = ((s <= cfg.max_saturation) & (v >= cfg.min_value) & (v <= cfg.max_value))
    if cfg.texture_px > 1:
        vf = v.astype(np.float32)
        k = (cfg.texture_px, cfg.texture_px)
        mean = cv2.blur(vf, k)
        spread = np.sqrt(np.maximum(cv2.blur(vf * vf, k) - mean * mean, 0.0))
        mask &= spread <= cfg.max_texture
    width = max(1, round(cfg.smooth_px * frame.shape[1] / 640))
    if width > 1:
        box = (width, max(1, width // 3))
        mask = cv2.blur(mask.astype(np.float32), box) > 0.5
    return mask


def line_mask(frame: np.ndarray, cfg: RoadFollowerConfig) -> np.ndarray:
    """Boolean HxW mask of the edge lines (yellow or white stripes) in an RGB frame."""
    hsv = cv2.cvtColor(np.ascontiguousarray(frame[..., :3]), cv2.COLOR_RGB2HSV)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    yellow = ((h >= cfg.line_hue[0]) & (h <= cfg.line_hue[1]) & (s >= cfg.line_min_saturation)
              & (v >= cfg.line_min_value))
    white = (s <= cfg.max_saturation) & (v >= cfg.white_min_value)
    lines = (yellow | white).astype(np.uint8)
    if cfg.line_px > 1:
        lines = cv2.dilate(lines, np.ones((1, cfg.line_px), np.uint8))
    return lines.astype(bool)


def run_around(row: np.ndarray, seed: int, min_len: int) -> tuple[int, int] | None:
    """(first, last) column of the run of True in `row` that holds `seed`, or else the run
    nearest to it at least `min_len` long; None when there is none."""
    padded = np.concatenate([[False], row, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    runs = [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)
            if b - a >= min_len]
    if not runs:
        return None
    return min(runs, key=lambda r: (0, 0) if r[0] <= seed <= r[1] else
               (1, min(abs(r[0] - seed), abs(r[1] - seed))))


class RoadFollower:
    """Frames and speeds → (steer, accel, brake), with what it saw in a diagnostics dict."""

    def __init__(self, config: RoadFollowerConfig | None = None) -> None:
        self.config = config or RoadFollowerConfig()
        self._last_offset: float | None = None
        self.spread: float | None = self.config.road_spread

    def reset(self) -> None:
        self._last_offset = None
        self.spread = self.config.road_spread

    def _row_centre(self, run: tuple[int, int], lines: np.ndarray, seed: int, y_frac: float
                    ) -> float:
        """The road's centre (column) on a row whose road run is `run`, bounded by the edge
        lines where they are and by the width prior where they are not."""
        cfg = self.config
        a, b = run
        w = lines.size
        reach = cfg.line_px + 2
        left_line = bool(lines[max(0, a - reach):a].any())
        right_line = bool(lines[b + 1:b + 1 + reach].any())
        width = b - a + 1
        below = y_frac - cfg.horizon_row
        if left_line and right_line and below > 0:
            measured = width / w / below
            if self.spread is None:
                self.spread = measured
            elif 0.5 * self.spread < measured < 2.0 * self.spread:
                self.spread += cfg.spread_rate * (measured - self.spread)
            return (a + b) / 2
        if self.spread is None or below <= 0:
            return (a + b) / 2
        expected = self.spread * below * w
        # one line seen: the gray beyond the run's other end is torn by tyre marks and shade,
        # or runs on into run-off; the line and the prior place the centre
        if left_line != right_line:
            return a + expected / 2 if left_line else b - expected / 2
        if width <= expected * cfg.width_slack:
            return (a + b) / 2
        return float(np.clip(seed, a + expected / 2, b - expected / 2))

    def centres(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Per sample row (nearest first): the road's centre as an offset from the picture's
        middle in half-widths (+ right; NaN where no road was found) and its width in
        widths; and the visible length (0: road ends at the near row, 1: at the horizon)."""
        cfg = self.config
        h, w = frame.shape[:2]
        top = int(cfg.horizon_row * h)
        bottom = int(cfg.near_row * h) + 1
        mask = np.zeros((h, w), bool)
        mask[top:bottom] = road_mask(frame[top:bottom], cfg)
        lines = np.zeros((h, w), bool)
        if cfg.edge_lines:
            lines[top:bottom] = line_mask(frame[top:bottom], cfg)
            mask &= ~lines
        ys = np.linspace(cfg.near_row * h, cfg.far_row * h, cfg.rows).astype(int)
        offsets = np.full(cfg.rows, np.nan)
        widths = np.zeros(cfg.rows)
        seed = w // 2
        min_len = max(2, int(cfg.min_run * w))
        for i, y in enumerate(ys):
            run = run_around(mask[y], seed, min_len)
            if run is None:
                break
            centre = self._row_centre(run, lines[y], seed, y / h)
            offsets[i] = (centre - w / 2) / (w / 2)
            widths[i] = (run[1] - run[0] + 1) / w
            seed = int(np.clip(centre, 0, w - 1))
        # how far up the centre line the road goes on: from the near row to the horizon
        length = 0.0
        col = w // 2 if np.isnan(offsets[0]) else int(w / 2 * (1 + offsets[0]))
        last = ys[0]
        for y in range(ys[0], top - 1, -1):
            run = run_around(mask[y], col, min_len)
            if run is None:
                break
            col = (run[0] + run[1]) // 2
            last = y
        if ys[0] > top:
            length = (ys[0] - last) / (ys[0] - top)
        return offsets, widths, length

    def act(self, frame: np.ndarray, speed_kmh: float | None
            ) -> tuple[np.ndarray, dict[str, Any]]:
        """The controls for `frame` (RGB, HxWx3) at `speed_kmh` (None: the HUD read nothing)."""
        cfg = self.config
        offsets, widths, length = self.centres(frame)
        found = ~np.isnan(offsets)
        if not found[0]:
            # no road under the car: hold the last steer direction, slow down
            steer = float(np.clip(cfg.kp * (self._last_offset or 0.0), -1, 1))
            accel, brake = self._speed_controls(cfg.min_speed, speed_kmh)
            return (np.array([steer, accel, brake], np.float32),
                    {"offroad": 1, "near": None, "far": None, "length": length,
                     "target": cfg.min_speed})
        near = float(np.mean(offsets[:cfg.near_rows][found[:cfg.near_rows]]))
        far_vals = offsets[cfg.near_rows:][found[cfg.near_rows:]]
        far = float(far_vals[-1]) if far_vals.size else near
        heading = far - near
        d = 0.0 if self._last_offset is None else near - self._last_offset
        self._last_offset = near
        steer = float(np.clip(cfg.kp * near + cfg.kh * heading + cfg.kd * d, -1.0, 1.0))
        bend = min(1.0, abs(heading) / cfg.bend_slow)
        view = 1.0 if length >= cfg.short_view else length / max(cfg.short_view, 1e-6)
        ease = min(1.0 - bend, view)
        target = cfg.min_speed + (cfg.max_speed - cfg.min_speed) * max(0.0, ease)
        accel, brake = self._speed_controls(target, speed_kmh)
        return (np.array([steer, accel, brake], np.float32),
                {"offroad": 0, "near": near, "far": far, "length": length, "target": target,
                 "width": float(widths[0])})

    def _speed_controls(self, target: float, speed: float | None) -> tuple[float, float]:
        cfg = self.config
        if speed is None:
            return cfg.unknown_speed_throttle, 0.0
        error = target - speed
        if error >= 0:
            return float(min(1.0, cfg.throttle_gain * error)), 0.0
        if -error > cfg.brake_margin:
            return 0.0, float(min(1.0, cfg.brake_gain * (-error - cfg.brake_margin)))
        return 0.0, 0.0
