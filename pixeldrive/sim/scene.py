"""A track with its painted texture and mipmaps, cached so resets reuse them."""

from __future__ import annotations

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
    def rgb_pyramid(self) -> list[np.ndarray]:
        if self._rgb_pyramid is None:
            self._rgb_pyramid = build_pyramid(self.texture.rgb)
        return self._rgb_pyramid


_CACHE: OrderedDict[tuple, TrackScene] = OrderedDict()
CACHE_SIZE = 6


def get_scene(track: int | str, difficulty: str = "normal", ppm: float = 4.0) -> TrackScene:
    """The scene for a track seed or name, from a small LRU cache."""
    key = (str(track), difficulty, ppm)
    scene = _CACHE.get(key)
    if scene is None:
        scene = TrackScene(get_track(track, difficulty), ppm)
        _CACHE[key] = scene
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return scene
