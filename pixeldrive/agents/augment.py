"""Batch augmentations of sampled image transitions, applied by ReplayMemory when asked.

A batch arrives as one array of frames per transition, shape (B, 2 * stack, H, W): the obs
stack then the next_obs stack. Both functions take fresh arrays (from fancy indexing), so
changing them leaves the memory as it was.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def mirror_half(frames: np.ndarray, actions: np.ndarray,
                mirror_action: Callable[[np.ndarray], np.ndarray],
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Half the transitions, drawn at random, as their left-right mirror image: obs and
    next_obs flipped together, the action through `mirror_action`. Valid where the world is
    mirror-symmetric, as the sim is: the mirrored transition is one it could produce."""
    flip = rng.random(len(frames)) < 0.5
    frames[flip] = frames[flip][..., ::-1]
    actions[flip] = mirror_action(actions[flip])
    return frames, actions


def shift_stacks(frames: np.ndarray, pad: int, rng: np.random.Generator) -> np.ndarray:
    """Every stack moved by its own random whole-pixel offset of up to `pad` in x and y, the
    edge pixels repeated into the gap (DrQ's augmentation): obs and next_obs of a transition
    get independent offsets, the frames within a stack the same one."""
    b, s2, h, w = frames.shape
    x = frames.reshape(2 * b, s2 // 2, h, w)
    padded = np.pad(x, ((0, 0), (0, 0), (pad, pad), (pad, pad)), mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, (h, w), axis=(2, 3))
    dy, dx = rng.integers(0, 2 * pad + 1, size=(2, 2 * b))
    # windows[i, :, dy, dx] is stack i shifted by (dy - pad, dx - pad)
    out = windows[np.arange(2 * b), :, dy, dx]
    return np.ascontiguousarray(out).reshape(b, s2, h, w)
