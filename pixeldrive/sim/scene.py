"""A track with its painted texture and mipmaps, cached so resets reuse them."""

from __future__ import annotations

import os
from collections import OrderedDict

import numpy as np

from .texture import TrackTexture, build_pyramid, build_texture
from .track import Track, get_track


class TrackScene:
    """Everything a camera needs for one track; the colour mipmaps are built on first use."""

    def __init__(self, track: Track, ppm: float = 4.0) -> None:
        self.track = track
        self.texture: TrackTexture = build_texture(track, ppm=ppm, seed=track.seed or 0)
        self.gray_pyramid: list[np.ndarray] = build_pyramid(self.texture.gray)
        self._rgb_pyramid: list[np.ndarray] | None = None
        self.world_to_tex = self.texture.world_to_texture()

    @property
    def nbytes(self) -> int:
        """Memory held by the scene's arrays (the colour mipmaps once built)."""
        arrays = [v for v in vars(self.texture).values() if isinstance(v, np.ndarray)]
        arrays += self.gray_pyramid + (self._rgb_pyramid or [])
        return sum(a.nbytes for a in arrays)

    @property
    def rgb_pyramid(self) -> list[np.ndarray]:
        if self._rgb_pyramid is None:
            self._rgb_pyramid = build_pyramid(self.texture.rgb)
        return self._rgb_pyramid


_CACHE: OrderedDict[tuple, TrackScene] = OrderedDict()
# Painting a track takes about half a second, as long as dozens of env steps, and training
# draws a track from its whole set (50 by default) at every reset: the cache holds scenes up
# to a memory budget (a scene takes about 40 MB; 2 GiB keeps 50 training tracks), not a count.
CACHE_MB = float(os.environ.get("PIXELDRIVE_SCENE_CACHE_MB", "2048"))


def get_scene(track: int | str, difficulty: str = "normal", ppm: float = 4.0) -> TrackScene:
    """The scene for a track seed or name, from an LRU cache of `CACHE_MB` megabytes (set
    with the PIXELDRIVE_SCENE_CACHE_MB environment variable); the newest scene always stays."""
    key = (str(track), difficulty, ppm)
    scene = _CACHE.get(key)
    if scene is None:
        scene = TrackScene(get_track(track, difficulty), ppm)
        _CACHE[key] = scene
        total = sum(s.nbytes for s in _CACHE.values())
        while len(_CACHE) > 1 and total > CACHE_MB * 2**20:
            total -= _CACHE.popitem(last=False)[1].nbytes
    else:
        _CACHE.move_to_end(key)
    return scene
