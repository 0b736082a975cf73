"""Batch augmentations of sampled image transitions, applied by ReplayMemory when asked.

A batch arrives as one array of frames per transition, shape (B, 2 * stack, H, W): the obs
stack then the next_obs stack. Both functions take fresh arrays (from fancy indexing), so
changing them leaves the memory as it was.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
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


def flat_road_shifts(horizon_row: float, offset: np.ndarray, yaw: np.ndarray,
                     height: int) -> np.ndarray:
    """(B, H) rightward shift in pixels of each image row when a camera over a flat road
    moves sideways by `offset` (the bottom row's shift, pixels) and turns by `yaw` (every
    row's shift, pixels): rows below the horizon move in proportion to their distance below
    it, the rows above by the yaw alone."""
    horizon = horizon_row * height
    below = np.clip(np.arange(height) - horizon, 0.0, None) / (height - horizon)
    return yaw[:, None] + offset[:, None] * below[None, :]


class ViewShift:
    """Recovery demonstrations synthesized from a driver that never left its line: each
    sampled stack is re-drawn as if the car stood off that line, and its steer is corrected
    back towards it (the shifted and rotated views of NVIDIA's DAVE-2).

    For a camera over a flat road, moving the car sideways moves a ground point at image row
    r sideways by an amount proportional to its distance below the horizon (r - horizon),
    and turning the car moves the whole scene sideways. A transition gets an offset o (the
    bottom row's shift) and a yaw y, both uniform within their bounds as fractions of the
    width; row r moves right by y + o * (r - horizon) / (height - horizon), the rows above
    the horizon by y alone, by linear interpolation, edge pixels repeated into the gap. The
    picture moved right means the road lies further right than where the driver was, so the
    steer gains `steer_per_offset * o + steer_per_yaw * y` (positive steer turns right).

    Pixels that never change across the demonstrations (the HUD's frames, a masked box) are
    the screen's, not the world's: `static` marks them and they keep their place.
    """

    def __init__(self, horizon_row: float, max_offset: float, max_yaw: float,
                 steer_per_offset: float, steer_per_yaw: float,
                 static: np.ndarray | None = None) -> None:
        if not 0.0 <= horizon_row < 1.0:
            raise ValueError(f"horizon_row must be in [0, 1), got {horizon_row}")
        if max_offset < 0 or max_yaw < 0:
            raise ValueError("max_offset and max_yaw must be ≥ 0")
        self.horizon_row, self.max_offset, self.max_yaw = horizon_row, max_offset, max_yaw
        self.steer_per_offset, self.steer_per_yaw = steer_per_offset, steer_per_yaw
        self.static = static

    @staticmethod
    def static_pixels(frames: np.ndarray, tolerance: float = 1.0, min_blob: int = 20
                      ) -> np.ndarray:
        """(H, W) bool: the pixels whose value stays within `tolerance` of their mean over
        `frames` (N, H, W), i.e. overlays drawn on the screen rather than the scene, each
        blob of at least `min_blob` pixels filled to its convex hull."""
        f = frames.astype(np.float32)
        still = (np.abs(f - f.mean(axis=0)).max(axis=0) <= tolerance).astype(np.uint8)
        # a gauge's face is still but its needle moves: each still blob of a few pixels or
        # more is kept whole, its convex hull, so no ghost of a needle moves with the scene
        count, labels, stats, _ = cv2.connectedComponentsWithStats(still, connectivity=8)
        for k in range(1, count):
            if stats[k, cv2.CC_STAT_AREA] >= min_blob:
                points = np.argwhere(labels == k)[:, ::-1].astype(np.int32)
                cv2.fillConvexPoly(still, cv2.convexHull(points), 1)
        return still.astype(bool)

    def row_shifts(self, offset: np.ndarray, yaw: np.ndarray, height: int) -> np.ndarray:
        """(B, H) rightward shift in pixels of each row, for offsets and yaws in pixels."""
        return flat_road_shifts(self.horizon_row, offset, yaw, height)

    def __call__(self, frames: np.ndarray, actions: np.ndarray,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        b, s2, h, w = frames.shape
        o = rng.uniform(-self.max_offset, self.max_offset, b)
        y = rng.uniform(-self.max_yaw, self.max_yaw, b)
        shift = self.row_shifts(o * w, y * w, h).astype(np.float32)  # (B, H) pixels
        src = np.arange(w, dtype=np.float32)[None, None, :] - shift[:, :, None]  # (B, H, W)
        # one remap per transition over its frames laid one above the other
        tall_y = np.repeat(np.arange(s2 * h, dtype=np.float32)[:, None], w, axis=1)
        out = np.empty_like(frames)
        for i in range(b):
            map_x = np.tile(src[i], (s2, 1))
            out[i] = cv2.remap(frames[i].reshape(s2 * h, w), map_x, tall_y, cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE).reshape(s2, h, w)
        if self.static is not None:
            # the overlays stay put, and scene pixels that would be drawn from an overlay's
            # pixels keep theirs, so no piece of the HUD slides across the road
            cols = np.clip(src, 0, w - 1)
            rows = np.arange(h)[None, :, None]
            keep = (self.static[None] | self.static[rows, np.floor(cols).astype(np.intp)]
                    | self.static[rows, np.ceil(cols).astype(np.intp)])
            keep = np.broadcast_to(keep[:, None], frames.shape)
            out[keep] = frames[keep]
        actions = actions.copy()
        actions[:, 0] = np.clip(actions[:, 0] + self.steer_per_offset * o
                                + self.steer_per_yaw * y, -1.0, 1.0)
        return out, actions
