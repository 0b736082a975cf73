"""Offscreen renderer: driver's-eye, chase and top-down views of the ground plane.

For a flat ground plane, the map from an output pixel to the point of the track texture it
sees is a projective transform (the precomputed camera rays, folded into one 3×3 matrix).
So a frame is `cv2.warpPerspective` of the texture with `WARP_INVERSE_MAP`, composed with the
car's pose: no per-pixel Python and no per-pixel arrays built per frame. Rows are grouped into
bands by how much ground one pixel covers, and each band samples the mipmap level that matches
its footprint, so distant rows average the texture instead of aliasing into noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .texture import TrackTexture, build_pyramid

CAMERAS = ("chase", "driver", "topdown")
SKY_TOP = np.array([110, 160, 225], np.float32)
SKY_HAZE = np.array([200, 215, 230], np.float32)
CAR_BODY = (235, 200, 40)  # bright yellow: stands out from asphalt in gray too
CAR_GLASS = (40, 50, 70)


@dataclass(frozen=True)
class CameraSpec:
    """Camera placement in the car frame (x forward, y left, z up) and lens."""

    kind: str = "chase"
    height: float = 4.0  # m above the ground
    offset: float = -8.0  # m along the car's axis (negative: behind the car's centre)
    pitch_deg: float = 20.0  # looking down
    hfov_deg: float = 90.0
    far: float = 220.0  # m: beyond this the ground fades into haze
    topdown_span: float = 60.0  # m shown across a top-down frame
    topdown_ahead: float = 20.0  # m the top-down view is shifted forward

    @staticmethod
    def preset(kind: str) -> CameraSpec:
        if kind == "chase":
            return CameraSpec()
        if kind == "driver":
            return CameraSpec(kind="driver", height=1.2, offset=0.4, pitch_deg=4.0, hfov_deg=80.0)
        if kind == "topdown":
            return CameraSpec(kind="topdown")
        raise ValueError(f"camera must be one of {CAMERAS}, got {kind!r}")


def _perspective_rays(spec: CameraSpec, width: int, height: int) -> np.ndarray:
    """3×3 matrix: output pixel (u, v, 1) → homogeneous ground point in the car frame."""
    th = math.radians(spec.pitch_deg)
    f = (width / 2) / math.tan(math.radians(spec.hfov_deg) / 2)
    au, bu = 1 / f, (0.5 - width / 2) / f
    av, bv = 1 / f, (0.5 - height / 2) / f
    # ray = forward + x_c * right - y_c * up, with the camera pitched down by th
    w_row = np.array([0.0, math.cos(th) * av, math.sin(th) + math.cos(th) * bv])
    x_row = spec.height * np.array([0.0, -math.sin(th) * av, math.cos(th) - math.sin(th) * bv])
    x_row = x_row + spec.offset * w_row
    y_row = spec.height * np.array([-au, 0.0, -bu])
    return np.stack([x_row, y_row, w_row])


def _topdown_rays(spec: CameraSpec, width: int, height: int) -> np.ndarray:
    mpp = spec.topdown_span / width
    return np.array([
        [0.0, -mpp, (height / 2 - 0.5) * mpp + spec.topdown_ahead],
        [-mpp, 0.0, (width / 2 - 0.5) * mpp],
        [0.0, 0.0, 1.0],
    ])


def _project(spec: CameraSpec, width: int, height: int, pts: np.ndarray) -> np.ndarray:
    """Car-frame 3-D points → output pixel coordinates (perspective cameras)."""
    th = math.radians(spec.pitch_deg)
    f = (width / 2) / math.tan(math.radians(spec.hfov_deg) / 2)
    rel = pts - np.array([spec.offset, 0.0, spec.height])
    fwd = np.array([math.cos(th), 0.0, -math.sin(th)])
    up = np.array([math.sin(th), 0.0, math.cos(th)])
    z = rel @ fwd
    u = (rel @ np.array([0.0, -1.0, 0.0])) / z * f + width / 2 - 0.5
    v = -(rel @ up) / z * f + height / 2 - 0.5
    return np.stack([u, v], axis=1)


class Camera:
    """Renders one view of one texture at a fixed output size."""

    def __init__(self, spec: CameraSpec, width: int, height: int, channels: int) -> None:
        if width <= 0 or height <= 0:
            raise ValueError(f"camera size must be positive, got {width}×{height}")
        self.spec, self.width, self.height, self.channels = spec, width, height, channels
        self.rays = (_topdown_rays if spec.kind == "topdown" else _perspective_rays)(
            spec, width, height)
        self.ground_start = self._first_ground_row()
        self.sky = self._sky_block()
        self.bands: list[tuple[int, int, int]] = []
        self.sprite, self.sprite_mask, self.sprite_box = self._car_sprite()
        self._texture: TrackTexture | None = None
        self._levels: list[tuple[np.ndarray, np.ndarray]] = []

    # -- construction ---------------------------------------------------------------------
    def _ground_xy(self, v: float, u: float) -> tuple[float, float, float]:
        x, y, w = self.rays @ np.array([u, v, 1.0])
        return x / w, y / w, w

    def _first_ground_row(self) -> int:
        if self.spec.kind == "topdown":
            return 0
        for v in range(self.height):
            x, _, w = self._ground_xy(v, self.width / 2)
            if w > 1e-9 and x - self.spec.offset < self.spec.far:
                return v
        return self.height

    def _sky_block(self) -> np.ndarray:
        rows = self.ground_start
        if rows == 0:
            return np.zeros((0, self.width) if self.channels == 1 else (0, self.width, 3), np.uint8)
        t = np.linspace(0.0, 1.0, max(rows, 1), dtype=np.float32)[:rows, None]
        rgb = SKY_TOP[None] * (1 - t) + SKY_HAZE[None] * t
        block = np.repeat(rgb[:, None, :], self.width, axis=1).astype(np.uint8)
        return cv2.cvtColor(block, cv2.COLOR_RGB2GRAY) if self.channels == 1 else block

    def _footprint(self, v: int) -> float:
        """Ground metres covered by one pixel of row v (the larger of its two extents)."""
        x0, y0, _ = self._ground_xy(v, self.width / 2)
        x1, y1, _ = self._ground_xy(v, self.width / 2 + 1)
        x2, y2, _ = self._ground_xy(v + 1, self.width / 2)
        return max(math.hypot(x1 - x0, y1 - y0), math.hypot(x2 - x0, y2 - y0))

    def _bands(self, ppm: float, levels: int) -> list[tuple[int, int, int]]:
        """(first row, end row, pyramid level): rows grouped by the level their footprint needs.

        A band takes the level of its farthest row, so no row samples finer than it can
        resolve.
        """
        def level(v: int) -> int:
            return int(np.clip(math.floor(math.log2(max(self._footprint(v) * ppm, 1e-6))), 0,
                               levels - 1))

        rows = list(range(self.ground_start, self.height))
        bands: list[tuple[int, int, int]] = []
        start = self.ground_start
        for i, v in enumerate(rows):
            if i + 1 == len(rows) or level(rows[i + 1]) != level(v):
                bands.append((start, v + 1, level(start)))
                start = v + 1
        return bands

    def _car_sprite(self) -> tuple[np.ndarray | None, np.ndarray | None, tuple[int, int, int, int]]:
        if self.spec.kind == "driver":
            return None, None, (0, 0, 0, 0)
        shape = (self.height, self.width, 3)
        img, mask = np.zeros(shape, np.uint8), np.zeros(shape[:2], np.uint8)
        length, half_w = 4.4, 0.95
        if self.spec.kind == "topdown":
            rays_inv = np.linalg.inv(self.rays)

            def to_px(p: np.ndarray) -> np.ndarray:
                h = np.c_[p[:, :2], np.ones(len(p))] @ rays_inv.T
                return h[:, :2] / h[:, 2:]
        else:
            def to_px(p: np.ndarray) -> np.ndarray:
                return _project(self.spec, self.width, self.height, p)

        def quad(xs: tuple[float, float], ys: tuple[float, float], zs: tuple[float, float]):
            return np.array([[xs[0], ys[0], zs[0]], [xs[1], ys[0], zs[1]],
                             [xs[1], ys[1], zs[1]], [xs[0], ys[1], zs[0]]])

        faces = [
            (quad((-length / 2, -length / 2), (half_w, -half_w), (0.25, 1.0)), CAR_BODY),  # rear
            (quad((-length / 2, length / 2), (half_w, -half_w), (1.0, 1.0)), CAR_BODY),  # top
            (quad((-0.9, 0.9), (0.75, -0.75), (1.0, 1.0)), CAR_GLASS),  # roof glass
        ]
        for pts, colour in faces:
            poly = np.round(to_px(pts) * 16).astype(np.int32).reshape(-1, 1, 2)
            cv2.fillPoly(img, [poly], colour, cv2.LINE_AA, 4)
            cv2.fillPoly(mask, [poly], 1, cv2.LINE_8, 4)
        ys, xs = np.nonzero(mask)
        if len(ys) == 0:
            return None, None, (0, 0, 0, 0)
        box = (int(ys.min()), int(ys.max()) + 1, int(xs.min()), int(xs.max()) + 1)
        if self.channels == 1:
            img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
        r0, r1, c0, c1 = box
        return (np.ascontiguousarray(img[r0:r1, c0:c1]),
                mask[r0:r1, c0:c1].astype(bool), box)

    # -- per track ------------------------------------------------------------------------
    def set_texture(self, texture: TrackTexture, pyramid: list[np.ndarray] | None = None) -> None:
        """Attach a track texture; per band, fold texture scale and row offset into matrices."""
        self._texture = texture
        pyr = pyramid
        if pyr is None:
            image = texture.gray if self.channels == 1 else texture.rgb
            if image is None:
                raise ValueError("this texture keeps no colour image: pass the scene's "
                                 "rgb_pyramid to set_texture for a colour camera")
            pyr = build_pyramid(image)
        world_to_tex = texture.world_to_texture()
        self.bands = self._bands(texture.ppm, len(pyr))
        self._levels = []
        for r0, _r1, level in self.bands:
            scale = np.diag([0.5**level, 0.5**level, 1.0])
            shift = np.array([[1.0, 0, 0], [0, 1.0, r0], [0, 0, 1.0]])
            self._levels.append((pyr[level], (scale @ world_to_tex, self.rays @ shift)))

    def render(self, x: float, y: float, heading: float, out: np.ndarray | None = None
               ) -> np.ndarray:
        """The view from a car at (x, y) facing `heading` (world frame, radians)."""
        if self._texture is None:
            raise RuntimeError("Camera.render called before set_texture")
        shape = (self.height, self.width) if self.channels == 1 else (
            self.height, self.width, 3)
        if out is None:
            out = np.empty(shape, np.uint8)
        c, s = math.cos(heading), math.sin(heading)
        pose = np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])
        g = self.ground_start
        if g:
            out[:g] = self.sky
        for (r0, r1, _), (src, (pre, post)) in zip(self.bands, self._levels, strict=True):
            cv2.warpPerspective(src, pre @ pose @ post, (self.width, r1 - r0), dst=out[r0:r1],
                                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_REFLECT)
        if self.sprite is not None:
            r0, r1, c0, c1 = self.sprite_box
            np.copyto(out[r0:r1, c0:c1], self.sprite, where=self.sprite_mask if
                      self.channels == 1 else self.sprite_mask[..., None])
        return out
