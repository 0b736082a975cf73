"""The HUD's speed drawn as a bar into the agent's frames (a game profile's `speed_bar`).

A game's speedometer is a few small digits or a thin needle, which a CNN at 128×128 gray
barely resolves, yet braking for a bend depends on how fast the car goes. The profile names
a box of the agent's frame where nothing of the scene shows (one the `mask` already blanks);
every observation gets there a white bar on black whose length is the speed the HUD reader
read, `full_scale_kmh` filling the box. The last pixel column is partly lit, so the bar's
length changes continuously with the speed. The bar never reaches the box's right end and
leaves one black row above and below it: the box's still black border keeps it a single
still blob for `ViewShift.static_pixels`, so the view shift leaves the bar where it is.

The same function paints the live frames (`ScreenEnv`) and frames recorded without the bar
(`dataset relabel`), so an agent sees the same picture whichever it learned from.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator


class SpeedBarConfig(BaseModel):
    """Where the speed bar goes, as fractions of the agent's frame, and its scale."""

    model_config = ConfigDict(extra="forbid")

    box: tuple[float, float, float, float]  # x, y, width, height as fractions of the frame
    full_scale_kmh: float = Field(300.0, gt=0.0)  # the speed that fills the box

    @model_validator(mode="after")
    def _inside(self) -> SpeedBarConfig:
        x, y, w, h = self.box
        if min(x, y) < 0 or w <= 0 or h <= 0 or x + w > 1 or y + h > 1:
            raise ValueError(f"box: x, y, width, height as fractions of the frame, inside it "
                             f"(x, y ≥ 0, width and height > 0, x + width and y + height ≤ 1); "
                             f"got {list(self.box)}")
        return self

    def pixels(self, height: int, width: int) -> tuple[int, int, int, int]:
        """The box in a frame's pixels: x, y, width, height (each at least 3)."""
        x, y, w, h = self.box
        x0, y0 = round(x * width), round(y * height)
        return (x0, y0, max(3, min(round(w * width), width - x0)),
                max(3, min(round(h * height), height - y0)))


def paint_speed_bar(frame: np.ndarray, speed_kmh: float, bar: SpeedBarConfig) -> np.ndarray:
    """`frame` (H, W) uint8 with the bar for `speed_kmh` painted into `bar.box`, in place
    (and returned): the box black, then rows 1 … h-2 of it white over
    `clip(speed / full_scale, 0, 1) × (w - 1)` pixels from its left edge, the last pixel lit
    in proportion to its covered part."""
    x0, y0, w, h = bar.pixels(*frame.shape[:2])
    frame[y0:y0 + h, x0:x0 + w] = 0
    speed = float(speed_kmh) if np.isfinite(speed_kmh) else 0.0
    length = float(np.clip(speed / bar.full_scale_kmh, 0.0, 1.0)) * (w - 1)
    whole = int(length)
    rows = slice(y0 + 1, y0 + h - 1)
    frame[rows, x0:x0 + whole] = 255
    if whole < w - 1:
        frame[rows, x0 + whole] = round(255 * (length - whole))
    return frame


class SpeedHold:
    """The speed to draw frame after frame: the last one read, where a frame's is unread
    (0 before any)."""

    def __init__(self) -> None:
        self.speed = 0.0

    def reset(self) -> None:
        self.speed = 0.0

    def __call__(self, speed_kmh: float | None) -> float:
        if speed_kmh is not None and np.isfinite(speed_kmh):
            self.speed = float(speed_kmh)
        return self.speed
