"""`HudReader`: numbers a game prints on its HUD (speed, lap), read with glyphs learned from
labelled examples of that game, not from a built-in font.

A field is a rectangle of the frame, an ink colour and a glyph set. Reading one: pixels near
the ink colour form a mask; the mask is split into glyphs (connected components, merged where
they overlap in x, so a seven-segment digit whose segments do not touch stays one glyph); each
glyph is normalised to a small fixed size (aspect kept, so a "1" stays narrow) and named by its
nearest labelled example. `learn_glyphs` builds a glyph set from crops and their labels: it
segments each labelled crop the same way and keeps the glyphs of crops whose glyph count
matches their label's length.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

GLYPH_H, GLYPH_W = 16, 14  # the normalised glyph's size
_MIN_PIXELS = 3  # fewer ink pixels than this: noise, not a glyph


@dataclass(frozen=True)
class HudField:
    """Where and how one number is printed: `region` (x, y, w, h) in frame pixels, the ink
    colour (R, G, B) and how far from it (max abs channel difference) a pixel still counts,
    and `pattern`, a regex whose first group is the number in the text read (e.g. r"(\\d+)/"
    for "2/20")."""

    region: tuple[int, int, int, int]
    ink: tuple[int, int, int]
    tolerance: int = 80
    pattern: str = r"(\d+)"

    def crop(self, frame: np.ndarray) -> np.ndarray:
        x, y, w, h = self.region
        return frame[y:y + h, x:x + w]

    def mask(self, crop_rgb: np.ndarray) -> np.ndarray:
        diff = np.abs(crop_rgb.astype(np.int16) - np.array(self.ink, np.int16))
        return diff.max(axis=-1) <= self.tolerance


def segment(mask: np.ndarray) -> list[np.ndarray]:
    """The glyphs of a binary mask, left to right, each its own tight binary crop."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), 8)
    boxes = [[int(s[0]), int(s[0] + s[2]), [i]] for i, s in enumerate(stats)
             if i > 0 and s[4] >= 1]
    boxes.sort(key=lambda b: b[0])
    merged: list[list] = []
    for x0, x1, ids in boxes:
        if merged:
            m = merged[-1]
            overlap = min(m[1], x1) - max(m[0], x0)
            if overlap >= 0:  # touching or overlapping columns: pieces of one glyph
                m[0], m[1], m[2] = min(m[0], x0), max(m[1], x1), m[2] + ids
                continue
        merged.append([x0, x1, ids])
    glyphs = []
    for _x0, _x1, ids in merged:
        g = np.isin(labels, ids)
        if g.sum() < _MIN_PIXELS:
            continue
        ys, xs = np.nonzero(g)
        glyphs.append(g[ys.min():ys.max() + 1, xs.min():xs.max() + 1])
    return glyphs


def normalise(glyph: np.ndarray) -> np.ndarray:
    """A tight binary glyph scaled to GLYPH_H rows (aspect kept), centred on GLYPH_W columns;
    float32 in [0, 1], flattened."""
    h, w = glyph.shape
    new_w = max(1, min(GLYPH_W, int(round(w * GLYPH_H / h))))
    g = cv2.resize(glyph.astype(np.float32), (new_w, GLYPH_H), interpolation=cv2.INTER_AREA)
    out = np.zeros((GLYPH_H, GLYPH_W), np.float32)
    x0 = (GLYPH_W - new_w) // 2
    out[:, x0:x0 + new_w] = g
    return out.ravel()


@dataclass
class GlyphSet:
    """Labelled normalised glyphs: `vectors` (n, GLYPH_H·GLYPH_W) and their characters."""

    vectors: np.ndarray
    chars: list[str]
    max_distance: float = 4.0  # a glyph farther than this from every example reads as None

    def classify(self, glyph: np.ndarray) -> str | None:
        d = np.linalg.norm(self.vectors - normalise(glyph), axis=1)
        i = int(np.argmin(d))
        return self.chars[i] if d[i] <= self.max_distance else None

    def save(self, path: str | Path) -> None:
        np.savez_compressed(path, vectors=self.vectors.astype(np.float16),
                            chars=np.array(self.chars), max_distance=self.max_distance)

    @classmethod
    def load(cls, path: str | Path) -> GlyphSet:
        with np.load(path) as d:
            return cls(d["vectors"].astype(np.float32), [str(c) for c in d["chars"]],
                       float(d["max_distance"]))


def learn_glyphs(crops: Sequence[np.ndarray], labels: Sequence[str], hud: HudField,
                 max_per_char: int = 40) -> GlyphSet:
    """A glyph set from RGB crops of `hud` and the text each shows (spaces ignored).

    Crops whose glyph count differs from their label's length are skipped (a merged or
    broken glyph would teach the wrong shape); at most `max_per_char` distinct examples are
    kept per character, the ones farthest from those already kept, so rare shapes survive.
    """
    per_char: dict[str, list[np.ndarray]] = {}
    for crop, label in zip(crops, labels, strict=True):
        text = label.replace(" ", "")
        glyphs = segment(hud.mask(crop))
        if len(glyphs) != len(text):
            continue
        for ch, g in zip(text, glyphs, strict=True):
            per_char.setdefault(ch, []).append(normalise(g))
    if not per_char:
        raise ValueError("no labelled crop segments into as many glyphs as its label has "
                         "characters; check the field's region and ink colour")
    vectors, chars = [], []
    for ch, vs in sorted(per_char.items()):
        kept = [vs[0]]
        for _ in range(min(max_per_char, len(vs)) - 1):
            d = np.min([np.linalg.norm(np.asarray(vs) - k, axis=1) for k in kept], axis=0)
            if d.max() <= 0.5:
                break  # the rest are copies of kept ones
            kept.append(vs[int(np.argmax(d))])
        vectors += kept
        chars += [ch] * len(kept)
    return GlyphSet(np.stack(vectors), chars)


def read_text(crop_rgb: np.ndarray, hud: HudField, glyphs: GlyphSet) -> str | None:
    """The characters in a crop of `hud`, or None when a glyph matches no example."""
    out = []
    for g in segment(hud.mask(crop_rgb)):
        ch = glyphs.classify(g)
        if ch is None:
            return None
        out.append(ch)
    return "".join(out) or None


@dataclass
class HudReader:
    """Reads a game's HUD numbers from full RGB frames (the game window's picture).

    `fields` maps a name ("speed", "lap") to its `HudField` and `glyphs` to its `GlyphSet`;
    `read(frame)` gives {name: int or None}. `from_profile_dir` loads what a profile lists.
    """

    fields: dict[str, HudField]
    glyphs: dict[str, GlyphSet]
    _patterns: dict[str, re.Pattern[str]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        missing = set(self.fields) - set(self.glyphs)
        if missing:
            raise ValueError(f"HUD fields without a glyph set: {', '.join(sorted(missing))}")
        self._patterns = {k: re.compile(f.pattern) for k, f in self.fields.items()}

    def read_field(self, name: str, frame: np.ndarray) -> int | None:
        f = self.fields[name]
        text = read_text(f.crop(frame), f, self.glyphs[name])
        m = self._patterns[name].fullmatch(text) if text else None
        return int(m.group(1)) if m else None

    def read(self, frame: np.ndarray) -> dict[str, int | None]:
        return {name: self.read_field(name, frame) for name in self.fields}

    def speed_kmh(self, frame: np.ndarray) -> int | None:
        return self.read_field("speed", frame)

    def lap(self, frame: np.ndarray) -> int | None:
        return self.read_field("lap", frame)

    @classmethod
    def from_profile(cls, profile: Any, names: Sequence[str] | None = None) -> HudReader:
        """The reader a `GameProfile`'s `hud` section describes (all fields, or `names`)."""
        from pixeldrive.games import games_dir

        chosen = list(profile.hud) if names is None else list(names)
        unknown = [n for n in chosen if n not in profile.hud]
        if unknown or not chosen:
            raise ValueError(f"game {profile.name!r} has no HUD field {', '.join(unknown)}; "
                             f"its hud section lists: {', '.join(profile.hud) or 'nothing'}")
        fields, glyphs = {}, {}
        for name in chosen:
            c = profile.hud[name]
            fields[name] = HudField(tuple(c.region), tuple(c.ink), c.tolerance, c.pattern)
            path = Path(c.glyphs) if Path(c.glyphs).is_absolute() else games_dir() / c.glyphs
            if not path.exists():
                raise ValueError(f"HUD field {name!r}: glyph set {path} not found; build it "
                                 f"with scripts/learn_hud_glyphs.py")
            glyphs[name] = GlyphSet.load(path)
        return cls(fields, glyphs)


@dataclass(frozen=True)
class HudSpeed:
    """A `HudReader`'s speed field as a `RewardEstimator` speedometer: m/s, None when unread.

    The game's own read-out is the truest speed a picture holds; where it reads, the estimator
    takes it instead of the ground's motion. It has no `region` for the estimator to mask: the
    field is cut from the full frame in window pixels."""

    reader: HudReader
    to_m_s: float = 1 / 3.6  # m/s per unit shown (km/h)

    def read(self, frame: np.ndarray) -> float | None:
        value = self.reader.read_field("speed", frame)
        return None if value is None else value * self.to_m_s

