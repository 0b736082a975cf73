"""`ControlGauge`: the driver's steer, throttle and brake read off a HUD that draws them.

Some games draw the controls of the car in view as bars: TORCS's "G graph" (bottom right,
on by default) draws, from one origin, the steer as a horizontal bar (to the left for a left
turn), the throttle as a bar upwards and the brake as a bar downwards, in one ink colour.
When the game's own driver (a TORCS robot) is in the car, reading those bars from the
picture gives its commands for every frame: demonstrations by an expert that sees the whole
game state, recorded through the screen alone (`record --source screen --controller game`).

A bar's length is the farthest ink pixel from the origin along its axis, within a band as
wide as the bar around it; a bar shorter than `dead_px` reads 0 (the three bars overlap
there). The agent must not see the gauge it is imitating: the profile's `mask` blanks it in
the observations.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field


class ControlGaugeConfig(BaseModel):
    """Where the bars are drawn (a profile's `control_gauge:` section), in window pixels."""

    model_config = ConfigDict(extra="forbid")

    origin: tuple[int, int]  # x, y of the pixel corner where the three bars start
    steer_px: float = Field(gt=0.0)  # a full-lock steer bar's length
    pedal_px: float = Field(gt=0.0)  # a full throttle / brake bar's length
    ink: tuple[int, int, int]  # the bars' colour, R, G, B
    tolerance: int = Field(60, ge=0, le=255)  # max channel difference from `ink`
    band_px: int = Field(1, ge=0, le=20)  # half the width of the band each bar is looked for in
    dead_px: int = Field(2, ge=0, le=50)  # bars are drawn over each other this close to the origin
    # 1: a steer bar to the right of the origin is a right turn (pixeldrive's + steer); -1:
    # it is a left turn
    steer_right: Literal[1, -1] = 1


class ControlGauge:
    """Frames → (steer, accel, brake) as the game's gauge shows them (steer + right)."""

    def __init__(self, config: ControlGaugeConfig) -> None:
        self.config = config

    def _ink(self, patch: np.ndarray) -> np.ndarray:
        diff = np.abs(patch[..., :3].astype(np.int16) - np.array(self.config.ink, np.int16))
        return diff.max(axis=-1) <= self.config.tolerance

    def read(self, frame: np.ndarray) -> np.ndarray:
        """The controls the gauge shows on an RGB frame (HxWx3): float32 [steer, accel,
        brake], steer in [-1, 1] (+ right), accel and brake in [0, 1]."""
        c = self.config
        h, w = frame.shape[:2]
        x0, y0 = c.origin
        if not (0 <= x0 < w and 0 <= y0 < h):
            raise ValueError(f"control_gauge.origin {list(c.origin)} is outside the "
                             f"{w}x{h} frame")
        reach_s, reach_p, b = int(np.ceil(c.steer_px)) + 2, int(np.ceil(c.pedal_px)) + 2, c.band_px
        lo_x, lo_y = max(0, x0 - reach_s), max(0, y0 - reach_p)
        # the origin is the corner between pixels where the bars start: a bar L px long to
        # the left covers x0-L .. x0-1, to the right x0 .. x0+L-1 (likewise up and down)
        row = self._ink(frame[max(0, y0 - b - 1):y0 + b + 1, lo_x:x0 + reach_s]).any(axis=0)
        col = self._ink(frame[lo_y:y0 + reach_p, max(0, x0 - b - 1):x0 + b + 1]).any(axis=1)
        left, right = self._extent(row[:x0 - lo_x][::-1]), self._extent(row[x0 - lo_x:])
        up, down = self._extent(col[:y0 - lo_y][::-1]), self._extent(col[y0 - lo_y:])
        steer = c.steer_right * (right - left) / c.steer_px
        return np.array([np.clip(steer, -1.0, 1.0), min(1.0, up / c.pedal_px),
                         min(1.0, down / c.pedal_px)], np.float32)

    def _extent(self, line: np.ndarray) -> int:
        """How far from the origin the farthest ink pixel of `line` (pixels in order away
        from it) reaches, in pixels; 0 when that is within the dead zone or there is none."""
        hits = np.flatnonzero(line)
        if hits.size == 0:
            return 0
        far = int(hits[-1]) + 1
        return far if far > self.config.dead_px else 0
