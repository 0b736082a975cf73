"""A track with its painted texture and mipmaps, cached so resets reuse them."""

from __future__ import annotations

import os
from collections import OrderedDict
from dataclasses import replace

import numpy as np

from .texture import TrackTexture, build_pyramid, build_texture
from .track import Track, get_track


class TrackScene:
    """Everything a camera needs for one track. Training renders gray frames only, so the
    colour image (more than half a scene's memory) is not kept: the colour mipmaps are
    painted again, identically, on first use (a window or an rgb_array render)."""

    def __init__(self, track: Track, ppm: float = 4.0, colour: bool = False) -> None:
        self.track = track
        self.ppm = ppm
        painted = self._paint()
        # a colour consumer known up front (a window) gets its mipmaps from this one painting
        self._rgb_pyramid: list[np.ndarray] | None = build_pyramid(painted.rgb) if colour else None
        self.texture: TrackTexture = replace(painted, rgb=None)
        self.gray_pyramid: list[np.ndarray] = build_pyramid(self.texture.gray)
        self.world_to_tex = self.texture.world_to_texture()

    def _paint(self) -> TrackTexture:
        return build_texture(self.track, ppm=self.ppm, seed=self.track.seed or 0)

    @property
    def nbytes(self) -> int:
        """Memory held by the scene's arrays (the colour mipmaps once built), each counted
        once (the gray pyramid's first level is the texture's gray image)."""
        arrays = [v for v in vars(self.texture).values() if isinstance(v, np.ndarray)]
        arrays += self.gray_pyramid + (self._rgb_pyramid or [])
        return sum({id(a): a.nbytes for a in arrays}.values())

    @property
    def rgb_pyramid(self) -> list[np.ndarray]:
        if self._rgb_pyramid is None:
            self._rgb_pyramid = build_pyramid(self._paint().rgb)
        return self._rgb_pyramid


_CACHE: OrderedDict[tuple, TrackScene] = OrderedDict()
# Painting a track takes about half a second, as long as dozens of env steps, and training
# draws a track from its whole set (50 by default) at every reset: the cache holds scenes up
# to a memory budget, not a count (a gray scene takes about 16 MB: 3 GiB keeps 190, the 50
# training tracks and the 20 held-out ones both ways round; a colour window adds about 28 MB).
CACHE_MB = float(os.environ.get("PIXELDRIVE_SCENE_CACHE_MB", "3072"))


def get_scene(track: int | str, difficulty: str = "normal", ppm: float = 4.0,
              colour: bool = False) -> TrackScene:
    """The scene for a track seed or name, from an LRU cache of `CACHE_MB` megabytes (set
    with the PIXELDRIVE_SCENE_CACHE_MB environment variable); the newest scene always stays.
    `colour`: the caller will render in colour, so a new scene keeps its colour mipmaps."""
    key = (str(track), difficulty, ppm)
    scene = _CACHE.get(key)
    if scene is None:
        scene = TrackScene(get_track(track, difficulty), ppm, colour=colour)
        _CACHE[key] = scene
        total = sum(s.nbytes for s in _CACHE.values())
        while len(_CACHE) > 1 and total > CACHE_MB * 2**20:
            total -= _CACHE.popitem(last=False)[1].nbytes
    else:
        _CACHE.move_to_end(key)
    return scene
