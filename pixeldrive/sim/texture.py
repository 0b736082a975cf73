"""The top-down texture of a track: grass, asphalt, lines, curbs, drawn once per track.

Everything the cameras show is sampled from this image (and its mipmap pyramid), so a frame
costs one warp per pyramid band instead of any drawing. The grass carries noise at several
scales so that motion over it shows up as pixel change at every distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .track import Track

GRASS = np.array([80, 140, 55], np.float32)
ASPHALT = (62, 62, 66)
LINE = (235, 235, 235)
CURB_RED = (200, 40, 40)
_SHIFT = 4  # fixed-point bits for sub-pixel cv2 drawing


@dataclass
class TrackTexture:
    """Colour and gray top-down images of a track plus the world→texture mapping."""

    rgb: np.ndarray | None  # (H, W, 3) uint8; None where only the gray image is kept
    gray: np.ndarray  # (H, W) uint8
    road_mask: np.ndarray  # (H, W) uint8, 1 on the road
    ppm: float  # texture pixels per metre
    x0: float  # world x at texture column 0
    y1: float  # world y at texture row 0 (texture rows grow southwards)

    def world_to_texture(self) -> np.ndarray:
        """3×3 matrix taking homogeneous world metres to texture pixel coordinates."""
        p = self.ppm
        return np.array([[p, 0.0, -self.x0 * p], [0.0, -p, self.y1 * p], [0.0, 0.0, 1.0]])


def _noise(rng: np.random.Generator, shape: tuple[int, int], cell: int) -> np.ndarray:
    """Smooth noise with features about `cell` pixels across, unit-ish amplitude."""
    h, w = shape
    small = rng.standard_normal((max(2, h // cell + 2), max(2, w // cell + 2))).astype(np.float32)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC if cell > 1 else cv2.INTER_NEAREST)


def _fixed(points_px: np.ndarray) -> np.ndarray:
    return np.round(points_px * (1 << _SHIFT)).astype(np.int32).reshape(-1, 1, 2)


def build_texture(track: Track, ppm: float = 4.0, margin: float = 60.0, seed: int = 0) -> TrackTexture:
    """Paint `track` at `ppm` pixels per metre with `margin` metres of grass around it."""
    x0, y0, x1, y1 = track.bounds(margin)
    w, h = int(np.ceil((x1 - x0) * ppm)), int(np.ceil((y1 - y0) * ppm))
    rng = np.random.default_rng([seed, 7])

    # grass: large patches, tufts and fine grain, so motion shows at every distance
    shade = 0.55 * _noise(rng, (h, w), 96) + 0.45 * _noise(rng, (h, w), 10)
    shade += 0.35 * rng.standard_normal((h, w), dtype=np.float32)
    # per channel: saturate(base * (1 + 0.22 * shade)) in one cv2 pass each
    img = cv2.merge([cv2.convertScaleAbs(shade, alpha=0.22 * float(c), beta=float(c))
                     for c in GRASS])
    del shade

    def to_px(pts: np.ndarray) -> np.ndarray:
        return np.stack([(pts[:, 0] - x0) * ppm, (y1 - pts[:, 1]) * ppm], axis=1)

    hw = track.half_width
    centre = to_px(track.points)
    road_mask = np.zeros((h, w), np.uint8)
    road_px = int(round(2 * hw * ppm))
    cv2.polylines(road_mask, [_fixed(centre)], True, 1, road_px, cv2.LINE_8, _SHIFT)

    # curbs on the outside of the edges where the road bends sharply
    curb_w = max(2, int(round(1.2 * ppm)))
    tight = np.abs(track.curvature) > 1 / 90
    stripe = (np.arange(track.n) * track.ds // 2.0).astype(int) % 2 == 0
    for side in (1.0, -1.0):
        edge = to_px(track.points + track.normals * side * (hw + 0.6))
        for colour, sel in ((CURB_RED, tight & stripe), (LINE, tight & ~stripe)):
            segs = [_fixed(edge[[i, (i + 1) % track.n]]) for i in np.flatnonzero(sel)]
            if segs:
                cv2.polylines(img, segs, False, colour, curb_w, cv2.LINE_8, _SHIFT)

    on_road = np.nonzero(road_mask)
    grain = np.round(6 * rng.standard_normal(len(on_road[0]), dtype=np.float32))
    img[on_road] = np.clip(np.asarray(ASPHALT, np.float32)[None] + grain[:, None], 0, 255)

    line_px = max(1, int(round(0.4 * ppm)))
    for side in (1.0, -1.0):
        edge = to_px(track.points + track.normals * side * (hw - 0.35))
        cv2.polylines(img, [_fixed(edge)], True, LINE, line_px, cv2.LINE_AA, _SHIFT)
    # dashed centre line: 3 m dash, 6 m gap
    period = max(1, int(round(9.0 / track.ds)))
    dash = max(1, int(round(3.0 / track.ds)))
    dashes = [_fixed(centre[i : i + dash + 1]) for i in range(0, track.n - dash, period)]
    cv2.polylines(img, dashes, False, LINE, line_px, cv2.LINE_AA, _SHIFT)
    # chequered start/finish line across the road at s = 0
    p, n, t = track.points[0], track.normals[0], track.tangents[0]
    cells = 8
    for k in range(cells):
        for row in range(2):
            if (k + row) % 2:
                continue
            a = -hw + 2 * hw * k / cells
            b = a + 2 * hw / cells
            quad = np.array([p + n * a + t * row, p + n * b + t * row,
                             p + n * b + t * (row + 1), p + n * a + t * (row + 1)])
            cv2.fillPoly(img, [_fixed(to_px(quad))], LINE, cv2.LINE_AA, _SHIFT)

    gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    return TrackTexture(img, gray, road_mask, ppm, x0, y1)


def build_pyramid(image: np.ndarray, min_size: int = 16) -> list[np.ndarray]:
    """Mipmap levels: level k has 2**k times coarser pixels than level 0."""
    levels = [image]
    while min(levels[-1].shape[:2]) // 2 >= min_size and len(levels) < 10:
        levels.append(cv2.pyrDown(levels[-1]))
    return levels
