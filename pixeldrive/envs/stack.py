"""Frame stacking shared by every pixel source (sim, screen, dataset replay)."""

from __future__ import annotations

import numpy as np


class FrameStacker:
    """Keeps the last `depth` frames, oldest first.

    At reset the first frame is repeated `depth` times — the convention the replay memory
    relies on when it rebuilds stacks at the start of an episode.
    """

    def __init__(self, depth: int, height: int, width: int) -> None:
        if depth < 1:
            raise ValueError(f"frame stack depth must be at least 1, got {depth}")
        self.depth = depth
        self._buf = np.zeros((depth, height, width), np.uint8)

    def reset(self, frame: np.ndarray) -> np.ndarray:
        self._buf[:] = frame
        return self._buf.copy()

    def push(self, frame: np.ndarray) -> np.ndarray:
        self._buf[:-1] = self._buf[1:]
        self._buf[-1] = frame
        return self._buf.copy()

    def observation(self) -> np.ndarray:
        return self._buf.copy()
