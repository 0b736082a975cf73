"""Where the ground is in a frame: camera models, the bird's-eye warp and view masks.

Every estimate in this package is made in metres on the ground plane, in the car frame
(x forward, y left, origin at the car's centre), so one pixel of flow or one pixel of lane
offset is a known distance whatever the camera. A camera is anything that yields the 3×3
homography from image pixels to that plane: a pinhole model (height, pitch, field of view,
the sim's cameras exactly) or four image points whose ground positions a game profile
measured.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

Rect = tuple[float, float, float, float]  # (x0, y0, x1, y1), fractions of width and height


def as_gray(frame: np.ndarray) -> np.ndarray:
    """A uint8 frame (HxW gray, HxWx3 RGB or HxWx4 RGBA) as HxW gray; anything else raises."""
    if not isinstance(frame, np.ndarray):
        raise ValueError(f"frame must be a numpy array (HxW gray or HxWx3 RGB uint8), got "
                         f"{type(frame).__name__}")
    if frame.dtype != np.uint8:
        raise ValueError(f"frame must be uint8 (HxW gray or HxWx3 RGB), got dtype {frame.dtype}")
    if frame.ndim == 2:
        gray = frame
    elif frame.ndim == 3 and frame.shape[2] == 3:
        gray = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    elif frame.ndim == 3 and frame.shape[2] == 4:
        gray = cv2.cvtColor(frame, cv2.COLOR_RGBA2GRAY)
    elif frame.ndim == 3 and frame.shape[2] == 1:
        gray = frame[..., 0]
    else:
        raise ValueError(f"frame must be HxW gray or HxWx3 RGB uint8, got shape {frame.shape}")
    if gray.shape[0] < 16 or gray.shape[1] < 16:
        raise ValueError(f"frame must be at least 16x16 pixels, got shape {frame.shape}")
    return np.ascontiguousarray(gray)


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera above a flat ground, fixed to the car (square pixels, centred axis).

    The focal length follows from the horizontal field of view and the frame width, as in the
    sim's renderer, so one model serves every frame size and aspect ratio.
    """

    height: float = 4.0  # m above the ground
    offset: float = -8.0  # m along the car's axis from its centre (negative: behind)
    pitch_deg: float = 20.0  # looking down
    hfov_deg: float = 90.0

    @staticmethod
    def from_spec(spec) -> PinholeCamera:
        """The model of a sim `CameraSpec` (perspective kinds only)."""
        if getattr(spec, "kind", "chase") == "topdown":
            raise ValueError("a top-down CameraSpec is not a pinhole view of the ground")
        return PinholeCamera(float(spec.height), float(spec.offset), float(spec.pitch_deg),
                             float(spec.hfov_deg))

    def image_to_ground(self, width: int, height: int) -> np.ndarray:
        """3×3: pixel (u, v, 1), centres at integers → homogeneous car-frame ground point."""
        th = math.radians(self.pitch_deg)
        f = (width / 2) / math.tan(math.radians(self.hfov_deg) / 2)
        au, bu = 1 / f, (0.5 - width / 2) / f
        av, bv = 1 / f, (0.5 - height / 2) / f
        # the ray through a pixel meets z = 0 at t = height / w, w its downward component
        w_row = np.array([0.0, math.cos(th) * av, math.sin(th) + math.cos(th) * bv])
        x_row = self.height * np.array([0.0, -math.sin(th) * av,
                                        math.cos(th) - math.sin(th) * bv])
        y_row = self.height * np.array([-au, 0.0, -bu])
        return np.stack([x_row + self.offset * w_row, y_row, w_row])

    def depth(self, pts: np.ndarray) -> np.ndarray:
        """Distance of car-frame 3-D points along the optical axis (negative: behind)."""
        th = math.radians(self.pitch_deg)
        rel = np.asarray(pts, np.float64) - np.array([self.offset, 0.0, self.height])
        return rel @ np.array([math.cos(th), 0.0, -math.sin(th)])

    def project(self, width: int, height: int, pts: np.ndarray) -> np.ndarray:
        """Car-frame 3-D points (N, 3) → pixel coordinates (N, 2); points must be in front."""
        th = math.radians(self.pitch_deg)
        f = (width / 2) / math.tan(math.radians(self.hfov_deg) / 2)
        rel = np.asarray(pts, np.float64) - np.array([self.offset, 0.0, self.height])
        z = rel @ np.array([math.cos(th), 0.0, -math.sin(th)])
        up = rel @ np.array([math.sin(th), 0.0, math.cos(th)])
        return np.stack([-rel[:, 1] / z * f + width / 2 - 0.5, -up / z * f + height / 2 - 0.5],
                        axis=1)


@dataclass(frozen=True)
class PointsCamera:
    """A camera known only by four (or more) image points and where they lie on the ground.

    `image_points` are fractions of the frame width and height, so the calibration holds at
    any capture size; `ground_points` are (forward, left) metres from the car's centre.
    """

    image_points: tuple[tuple[float, float], ...]
    ground_points: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if len(self.image_points) != len(self.ground_points) or len(self.image_points) < 4:
            raise ValueError("PointsCamera needs at least 4 image points and as many ground "
                             "points")

    def image_to_ground(self, width: int, height: int) -> np.ndarray:
        img = np.asarray(self.image_points, np.float64) * np.array([width, height]) - 0.5
        gnd = np.asarray(self.ground_points, np.float64)
        h, _ = cv2.findHomography(img, gnd, 0)
        if h is None:
            raise ValueError("PointsCamera: the points do not define a homography")
        return h

    def project(self, width: int, height: int, pts: np.ndarray) -> np.ndarray:
        """Ground points (N, 2 or 3; the height is ignored) → pixel coordinates."""
        inv = np.linalg.inv(self.image_to_ground(width, height))
        p = np.c_[np.asarray(pts, np.float64)[:, :2], np.ones(len(pts))] @ inv.T
        return p[:, :2] / p[:, 2:]


GroundCamera = PinholeCamera | PointsCamera

SIM_CHASE = PinholeCamera()
# the sim's car body seen from the chase camera: 4.4 m long, 1.9 m wide, up to 1 m tall
SIM_CAR_BOX = (-2.2, 2.2, -0.95, 0.95, 0.0, 1.0)


@dataclass(frozen=True)
class ViewMask:
    """Pixels that never show the ground: HUD rectangles and the car body fixed in the view.

    `rects` are (x0, y0, x1, y1) fractions of the frame; `car_box` is (x0, x1, y0, y1, z0, z1)
    metres in the car frame, projected through a pinhole camera (ignored for other models);
    `margin` pixels are added around everything masked, because overlays blend into their
    surroundings.
    """

    rects: tuple[Rect, ...] = ()
    car_box: tuple[float, float, float, float, float, float] | None = SIM_CAR_BOX
    margin: int = 2

    def excluded(self, camera: GroundCamera, width: int, height: int) -> np.ndarray:
        """uint8 mask, 1 where the pixel is excluded."""
        m = np.zeros((height, width), np.uint8)
        for x0, y0, x1, y1 in self.rects:
            c0, c1 = int(math.floor(x0 * width)), int(math.ceil(x1 * width))
            r0, r1 = int(math.floor(y0 * height)), int(math.ceil(y1 * height))
            m[max(r0, 0):max(r1, 0), max(c0, 0):max(c1, 0)] = 1
        if self.car_box is not None and isinstance(camera, PinholeCamera):
            x0, x1, y0, y1, z0, z1 = self.car_box
            corners = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
            # a body around or behind the camera (a driver's-eye view) has no image here
            if np.all(camera.depth(corners) > 0.05):
                px = camera.project(width, height, corners)
                hull = cv2.convexHull(np.round(px * 16).astype(np.int32))
                cv2.fillConvexPoly(m, hull, 1, cv2.LINE_8, 4)
        if self.margin > 0 and m.any():
            k = 2 * self.margin + 1
            m = cv2.dilate(m, np.ones((k, k), np.uint8))
        return m


@dataclass(frozen=True)
class GroundGrid:
    """A bird's-eye raster of the ground: rows run from `x_max` (top) back to `x_min`,
    columns from `y_max` (left) to `-y_max` (right), `res` metres per pixel."""

    x_min: float = -6.0
    x_max: float = 24.0
    y_max: float = 14.0
    res: float = 0.1

    @property
    def shape(self) -> tuple[int, int]:
        return (int(round((self.x_max - self.x_min) / self.res)),
                int(round(2 * self.y_max / self.res)))

    def pixel_to_ground(self) -> np.ndarray:
        """3×3: grid pixel (col, row, 1) → ground (x, y, 1)."""
        r = self.res
        return np.array([[0.0, -r, self.x_max - 0.5 * r], [-r, 0.0, self.y_max - 0.5 * r],
                         [0.0, 0.0, 1.0]])

    def ground_to_pixel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ground (x, y) → grid (col, row), floats."""
        return (self.y_max - y) / self.res - 0.5, (self.x_max - x) / self.res - 0.5


@dataclass
class BirdsEye:
    """The inverse-perspective warp of one camera at one frame size onto one ground grid.

    `valid` marks grid pixels that the camera sees (in view, below the horizon, not masked,
    and nearer than `far` metres, where the ground still has resolution).
    """

    camera: GroundCamera
    width: int
    height: int
    grid: GroundGrid
    mask: ViewMask = field(default_factory=ViewMask)
    far: float = 60.0
    to_image: np.ndarray = field(init=False)
    to_ground: np.ndarray = field(init=False)
    excluded: np.ndarray = field(init=False)
    valid: np.ndarray = field(init=False)
    ground_rows: int = field(init=False)

    def __post_init__(self) -> None:
        self.to_ground = self.camera.image_to_ground(self.width, self.height)
        self.to_image = np.linalg.inv(self.to_ground) @ self.grid.pixel_to_ground()
        self.excluded = self.camera_mask()
        inside = np.ones((self.height, self.width), np.uint8)
        inside[self.excluded > 0] = 0
        # a 1-pixel border of zeros keeps the interpolated edge of the view out of `valid`
        inside[[0, -1], :] = 0
        inside[:, [0, -1]] = 0
        gh, gw = self.grid.shape
        warped = cv2.warpPerspective(inside, self.to_image, (gw, gh),
                                     flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        valid = warped > 0
        # homogeneous w of each grid pixel's image point: negative means behind the camera
        cols, rows = np.meshgrid(np.arange(gw, dtype=np.float64), np.arange(gh, dtype=np.float64))
        w = (self.to_image[2, 0] * cols + self.to_image[2, 1] * rows + self.to_image[2, 2])
        gx = self.grid.x_max - (rows + 0.5) * self.grid.res
        valid &= w > 0
        if isinstance(self.camera, PinholeCamera):
            valid &= (gx - self.camera.offset) < self.far
        self.valid = valid
        self.ground_rows = self._first_ground_row()

    def camera_mask(self) -> np.ndarray:
        """Image pixels excluded from the ground: the view mask plus everything above the
        horizon."""
        m = self.mask.excluded(self.camera, self.width, self.height)
        v = np.arange(self.height, dtype=np.float64)
        u = np.full_like(v, self.width / 2)
        w = self.to_ground[2, 0] * u + self.to_ground[2, 1] * v + self.to_ground[2, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = (self.to_ground[0, 0] * u + self.to_ground[0, 1] * v + self.to_ground[0, 2]) / w
        sky = (w <= 1e-9) | (x > self.far + getattr(self.camera, "offset", 0.0))
        m[sky] = 1
        return m

    def _first_ground_row(self) -> int:
        rows = np.flatnonzero(self.excluded.min(axis=1) == 0)
        return int(rows[0]) if len(rows) else self.height

    def warp(self, image: np.ndarray, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
        gh, gw = self.grid.shape
        return cv2.warpPerspective(image, self.to_image, (gw, gh),
                                   flags=interpolation | cv2.WARP_INVERSE_MAP,
                                   borderMode=cv2.BORDER_REPLICATE)

    def pixels_to_ground(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image pixel coordinates → car-frame ground metres (x forward, y left)."""
        h = self.to_ground
        w = h[2, 0] * u + h[2, 1] * v + h[2, 2]
        return ((h[0, 0] * u + h[0, 1] * v + h[0, 2]) / w,
                (h[1, 0] * u + h[1, 1] * v + h[1, 2]) / w)


def working_size(shape: Sequence[int], work_width: int) -> tuple[int, int]:
    """(width, height) a frame of `shape` is scaled to: `work_width` wide, aspect kept."""
    h, w = int(shape[0]), int(shape[1])
    if w <= work_width:
        return w, h
    return work_width, max(16, int(round(h * work_width / w)))


def prepare(frame: np.ndarray, work_width: int) -> np.ndarray:
    """Any accepted frame (see `as_gray`) as gray at working size: wider frames are
    area-averaged down, which costs little and keeps every size on the same tuning."""
    gray = as_gray(frame)
    w, h = working_size(gray.shape, work_width)
    if (w, h) != (gray.shape[1], gray.shape[0]):
        gray = cv2.resize(gray, (w, h), interpolation=cv2.INTER_AREA)
    return gray


def normalise(gray: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """float32 z-score over the valid pixels: cancels global brightness and contrast."""
    g = gray.astype(np.float32)
    vals = g[valid]
    if vals.size < 16:
        return g - g.mean()
    mu, sd = float(vals.mean()), float(vals.std())
    return (g - mu) / max(sd, 1.0)
