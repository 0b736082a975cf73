"""Videos of episodes: what the cameras showed, as mp4."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np


class VideoWriter:
    """An mp4 written to a temporary name and renamed on close, so no half file remains."""

    def __init__(self, path: str | os.PathLike, fps: float, size: tuple[int, int]) -> None:
        self.path = Path(path)
        if self.path.parent and not self.path.parent.exists():
            raise FileNotFoundError(f"video folder {self.path.parent} does not exist")
        self._tmp = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix or '.mp4'}")
        self._writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
        if not self._writer.isOpened():
            raise RuntimeError(f"cannot open a video writer for {self.path} (codec mp4v)")
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        self._writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        self._writer.release()
        if keep and self.frames:
            os.replace(self._tmp, self.path)
        elif self._tmp.exists():
            self._tmp.unlink()
