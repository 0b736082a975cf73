"""Frame preprocessing shared by every source: RGB or gray of any size → gray size×size.

Pyramid halving first, then one area resize: close to a plain area resize in quality at a
third of its cost for large frames (the non-integer ratio is what makes area resizing slow).
"""

from __future__ import annotations

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .stack import FrameStacker


def preprocess_frame(frame: np.ndarray, size: int = 128) -> np.ndarray:
    """`HxW` gray or `HxWx3`/`HxWx4` RGB(A) uint8 → `(size, size)` uint8 gray."""
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
        raise ValueError(f"a frame must be a uint8 numpy array, got "
                         f"{getattr(frame, 'dtype', type(frame).__name__)}")
    if frame.ndim == 3 and frame.shape[2] in (3, 4):
        gray = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY if frame.shape[2] == 3 else
                            cv2.COLOR_RGBA2GRAY)
    elif frame.ndim == 2:
        gray = frame
    else:
        raise ValueError(f"a frame must be HxW gray or HxWx3 RGB, got shape {frame.shape}")
    h, w = gray.shape
    while min(h, w) >= 4 * size:
        gray = cv2.pyrDown(gray)
        h, w = gray.shape
    if (h, w) == (size, size):
        return np.ascontiguousarray(gray)
    return cv2.resize(gray, (size, size), interpolation=cv2.INTER_AREA)


class PixelPreprocess(gym.Wrapper):
    """Any env with image observations → stacked `(stack, size, size)` uint8 gray frames."""

    def __init__(self, env: gym.Env, size: int = 128, stack: int = 4) -> None:
        super().__init__(env)
        shape = getattr(env.observation_space, "shape", None)
        if shape is None or len(shape) not in (2, 3):
            raise ValueError(f"{env.spec.id if env.spec else env}: observations must be images "
                             f"(HxW or HxWxC), got observation space {env.observation_space}")
        self.size = size
        self._stacker = FrameStacker(stack, size, size)
        self.observation_space = spaces.Box(0, 255, (stack, size, size), np.uint8)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self._stacker.reset(preprocess_frame(np.asarray(obs), self.size)), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        frame = preprocess_frame(np.asarray(obs), self.size)
        return self._stacker.push(frame), reward, terminated, truncated, info
