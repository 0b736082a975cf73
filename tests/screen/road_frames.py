"""Synthetic road pictures for the road follower's tests: sky, grass and a gray road."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

H, W = 480, 640
HORIZON = 240
GRASS = (40, 140, 40)  # saturated: not road
ASPHALT = (110, 110, 110)  # gray, V 110: road
SKY = (120, 160, 230)


def synthetic(centre: Callable[[int], float], half_width: Callable[[int], float]
              ) -> np.ndarray:
    """An RGB frame: sky above the horizon, grass below, a gray road whose centre and half
    width (pixels) at row y are given."""
    frame = np.empty((H, W, 3), np.uint8)
    frame[:HORIZON] = SKY
    frame[HORIZON:] = GRASS
    xs = np.arange(W)
    for y in range(HORIZON, H):
        c, hw = centre(y), half_width(y)
        frame[y, (xs >= c - hw) & (xs < c + hw)] = ASPHALT
    return frame


def perspective(y: int) -> float:
    return 40 + 0.9 * (y - HORIZON)  # wider near the bottom
