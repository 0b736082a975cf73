"""`SpeedometerReader`: a game's digital speed read-out, read from its screen region.

Many driving games print the speed on the HUD. Where a profile says where, the number is
read by template matching: the region is binarised (Otsu, so brightness does not matter),
split into glyphs by connected components, and each glyph is compared with the digits 0–9
rendered in a few fonts and stroke widths. Glyphs and templates are normalised the same way
— scaled to a fixed height and centred on a fixed-width canvas — so a read-out of any size
matches; a narrow "1" stays narrow instead of being stretched into a bar. A region with no
clear digits reads as None, not as a number.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .geometry import Rect, as_gray

GLYPH_H, GLYPH_W = 28, 24
FONTS = (cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_PLAIN,
         cv2.FONT_HERSHEY_COMPLEX)


def _normalise_glyph(binary: np.ndarray) -> np.ndarray | None:
    """A binary glyph (white on black) scaled to GLYPH_H and centred on GLYPH_W, float."""
    ys, xs = np.nonzero(binary)
    if len(ys) == 0:
        return None
    crop = binary[ys.min():ys.max() + 1, xs.min():xs.max() + 1].astype(np.float32)
    h, w = crop.shape
    new_w = max(1, min(GLYPH_W, int(round(w * GLYPH_H / h))))
    g = cv2.resize(crop, (new_w, GLYPH_H), interpolation=cv2.INTER_AREA)
    out = np.zeros((GLYPH_H, GLYPH_W), np.float32)
    x0 = (GLYPH_W - new_w) // 2
    out[:, x0:x0 + new_w] = g
    return out


def _templates(fonts: tuple[int, ...], thicknesses: tuple[int, ...]) -> np.ndarray:
    """(n, GLYPH_H·GLYPH_W) zero-mean unit-norm templates; row i is digit i % 10."""
    rows = []
    for font in fonts:
        for thick in thicknesses:
            for d in range(10):
                canvas = np.zeros((96, 96), np.uint8)
                cv2.putText(canvas, str(d), (16, 72), font, 2.0, 255, thick, cv2.LINE_AA)
                g = _normalise_glyph(canvas > 127)
                rows.append(_unit(g))
    return np.stack(rows)


def _unit(g: np.ndarray) -> np.ndarray:
    v = g.ravel() - g.mean()
    return v / max(float(np.linalg.norm(v)), 1e-6)


@dataclass(frozen=True)
class SpeedometerReader:
    """Reads the integer a HUD shows in `region` and converts it to m/s.

    Args:
        region: (x0, y0, x1, y1), fractions of the frame, around the digits only.
        to_m_s: m/s per displayed unit (1/3.6 for km/h, 0.44704 for mph).
        light_digits: True for light digits on a darker ground, False for dark on light,
            None to decide per frame (the minority colour is taken as the digits).
        min_score: correlation every glyph needs with its best template.
        fonts, thicknesses: the rendered digit shapes matched against.
    """

    region: Rect
    to_m_s: float = 1 / 3.6
    light_digits: bool | None = None
    min_score: float = 0.6
    max_digits: int = 4
    fonts: tuple[int, ...] = FONTS
    thicknesses: tuple[int, ...] = (2, 4, 6)
    _bank: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        x0, y0, x1, y1 = self.region
        if not (0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1):
            raise ValueError(f"region must be (x0, y0, x1, y1) fractions with x0 < x1 and "
                             f"y0 < y1, got {self.region}")
        object.__setattr__(self, "_bank", _templates(self.fonts, self.thicknesses))

    def crop(self, frame: np.ndarray) -> np.ndarray:
        gray = as_gray(frame)
        h, w = gray.shape
        x0, y0, x1, y1 = self.region
        return gray[int(y0 * h):max(int(y0 * h) + 1, int(round(y1 * h))),
                    int(x0 * w):max(int(x0 * w) + 1, int(round(x1 * w)))]

    def read_value(self, frame: np.ndarray) -> int | None:
        """The number shown, or None when the region holds no clear digits."""
        roi = self.crop(frame)
        if roi.shape[0] < 6 or roi.shape[1] < 4 or int(roi.max()) - int(roi.min()) < 40:
            return None
        scale = max(1.0, 48.0 / roi.shape[0])
        if scale > 1.0:
            roi = cv2.resize(roi, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
        _, binary = cv2.threshold(roi, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        light = self.light_digits
        if light is None:
            light = (binary > 0).mean() < 0.5
        if not light:
            binary = 255 - binary
        n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
        tall = 0.45 * roi.shape[0]
        boxes = [i for i in range(1, n) if stats[i, cv2.CC_STAT_HEIGHT] >= tall]
        if not boxes or len(boxes) > self.max_digits:
            return None
        value = 0
        for i in sorted(boxes, key=lambda i: stats[i, cv2.CC_STAT_LEFT]):
            x, y, w, h = (stats[i, k] for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                               cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
            g = _normalise_glyph(labels[y:y + h, x:x + w] == i)
            if g is None:
                return None
            scores = self._bank @ _unit(g)
            best = int(np.argmax(scores))
            if scores[best] < self.min_score:
                return None
            value = 10 * value + best % 10
        return value

    def read(self, frame: np.ndarray) -> float | None:
        """The speed shown, in m/s, or None."""
        v = self.read_value(frame)
        return None if v is None else v * self.to_m_s
