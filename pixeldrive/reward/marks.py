"""Road markings on the bird's-eye view: paint pixels and the edges of the road surface.

Two kinds of evidence, both placed in metres on the ground:

- paint: bright structure narrower than a white top-hat's kernel. The kernel widens with
  distance, as a line's blurred width does, so that it stays just wider than a line and
  drops broad bright blocks such as curbs;
- edges: strong brightness gradients, with their direction. The inner edge of an edge line
  (dark road surface on one side, paint on the other) sits at a fixed offset and is not
  moved by curbs or rumble strips painted beyond the line, which merge with the line itself.

Thresholds are outliers of each response over the view, not fixed levels, so a frame of
plain texture z-scored to the spread of a road does not turn into markings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .geometry import BirdsEye, GroundGrid, normalise


@dataclass(frozen=True)
class MarkSettings:
    # (up to x metres ahead, top-hat kernel metres), nearest band first
    tophat_m: tuple[tuple[float, float], ...] = ((4.0, 1.4), (12.0, 1.7), (math.inf, 2.2))
    line_threshold: float = 1.0  # top-hat response (z units) that counts as paint
    edge_threshold: float = 6.0  # gradient (z units per metre) that counts as an edge
    texture_factor: float = 3.0  # ... and at least this many times the response's 90th pct
    edge_texture_factor: float = 3.0  # the same for edges
    max_far: float = 24.0  # metres ahead beyond which nothing is taken


@dataclass(frozen=True)
class Marks:
    """Paint points (x, y, w) and edge points (ex, ey, ew, egx, egy): ground metres, car
    frame; w/ew strengths; (egx, egy) the unit direction towards the brighter side."""

    x: np.ndarray
    y: np.ndarray
    w: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    ew: np.ndarray
    egx: np.ndarray
    egy: np.ndarray


class MarkFinder:
    """Paint and edge points of one bird's-eye grid."""

    def __init__(self, grid: GroundGrid, settings: MarkSettings | None = None) -> None:
        self.grid, self.settings = grid, settings or MarkSettings()
        g = grid
        self._bands: list[tuple[int, int, np.ndarray]] = []
        end = g.shape[0]
        for upto, size in self.settings.tophat_m:
            # grid rows run from x_max down: the band nearer than `upto` is at the bottom
            start = int(np.clip(np.ceil((g.x_max - upto) / g.res), 0, end))
            k = max(3, int(round(size / g.res)) | 1)
            self._bands.append((start, end,
                                cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))))
            end = start
        self._inner: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def ground_view(self, gray: np.ndarray, be: BirdsEye) -> np.ndarray:
        """The z-scored bird's-eye view; excluded image pixels are filled with the ground's
        median first so that overlays leave no edges in it."""
        ok = be.excluded == 0
        img = gray.copy()
        if ok.any():
            img[~ok] = np.uint8(np.median(gray[ok]))
        z = normalise(be.warp(img).astype(np.float32), be.valid)
        z[~be.valid] = 0.0
        return z

    def _interior(self, be: BirdsEye) -> tuple[np.ndarray, np.ndarray]:
        """Valid pixels away from the border of the view, where the view's own edge would
        read as structure: (for the top-hat, for the gradient)."""
        key = id(be)
        if key not in self._inner:
            v = be.valid.astype(np.uint8)
            rows = np.arange(v.shape[0])[:, None]
            near = (self.grid.x_max - (rows + 0.5) * self.grid.res) < self.settings.max_far
            v = v * near
            self._inner[key] = (cv2.erode(v, np.ones((3, 3), np.uint8)) > 0,
                                cv2.erode(v, np.ones((7, 7), np.uint8)) > 0)
        return self._inner[key]

    def find(self, z: np.ndarray, be: BirdsEye) -> Marks:
        s, g = self.settings, self.grid
        inner, inner_edge = self._interior(be)
        th = np.zeros_like(z)
        for r0, r1, kern in self._bands:
            if r1 <= r0:
                continue
            pad = kern.shape[0]
            a, b = max(0, r0 - pad), min(z.shape[0], r1 + pad)
            th[r0:r1] = cv2.morphologyEx(z[a:b], cv2.MORPH_TOPHAT, kern)[r0 - a:r1 - a]
        rows, cols = self._outliers(th, inner, s.line_threshold, s.texture_factor)
        x = g.x_max - (rows + 0.5) * g.res
        y = g.y_max - (cols + 0.5) * g.res
        w = np.minimum(th[rows, cols], 4.0)

        sm = cv2.GaussianBlur(z, (0, 0), 1.0)
        # Sobel's 3×3 kernel sums to 8 pixels of run: per metre, over 8·res
        d_col = cv2.Sobel(sm, cv2.CV_32F, 1, 0, ksize=3) / (8 * g.res)
        d_row = cv2.Sobel(sm, cv2.CV_32F, 0, 1, ksize=3) / (8 * g.res)
        mag = np.hypot(d_col, d_row)
        er, ec = self._outliers(mag, inner_edge, s.edge_threshold, s.edge_texture_factor)
        m = np.maximum(mag[er, ec], 1e-6)
        # grid columns run towards −y and rows towards −x
        egx, egy = -d_row[er, ec] / m, -d_col[er, ec] / m
        return Marks(x, y, w, g.x_max - (er + 0.5) * g.res, g.y_max - (ec + 0.5) * g.res,
                     np.minimum(m / s.edge_threshold, 3.0), egx, egy)

    def _outliers(self, resp: np.ndarray, where: np.ndarray, floor: float, factor: float):
        vals = resp[where]
        bar = floor
        if vals.size:
            bar = max(bar, factor * float(np.percentile(vals, 90)))
        return np.nonzero(where & (resp > bar))
