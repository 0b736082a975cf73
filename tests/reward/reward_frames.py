"""Frames with known geometry for the reward estimator tests.

Two sources: the sim's own `Camera` at a chosen pose (its truth from `RaceSim`), and
hand-drawn ground canvases (a road, or plain texture) projected through the chase camera's
homography, which know their offset, angle and motion by construction.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from pixeldrive.reward.geometry import SIM_CHASE, PinholeCamera
from pixeldrive.sim import RaceSim

CANVAS_RES = 0.05  # m per canvas pixel
CANVAS_X = (-20.0, 80.0)  # forward extent, m
CANVAS_Y = 50.0  # |lateral| extent, m


def sim_pose(scene, s: float, lateral: float = 0.0, heading: float = 0.0):
    """(x, y, heading) of a car at arc length s, `lateral` m left of the centre, turned by
    `heading` rad from the road, and the sim's truth there."""
    sim = RaceSim(scene.track)
    sim.reset(s=s, lateral=lateral, heading_offset=heading)
    return (sim.car.x, sim.car.y, sim.car.heading), sim.truth()


def _canvas_to_ground() -> np.ndarray:
    r = CANVAS_RES
    return np.array([[0.0, -r, CANVAS_X[1]], [-r, 0.0, CANVAS_Y], [0.0, 0.0, 1.0]])


def project_canvas(canvas: np.ndarray, camera: PinholeCamera = SIM_CHASE, width: int = 128,
                   height: int = 128, pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
                   sky: int = 200) -> np.ndarray:
    """What `camera` on a car at `pose` (x, y, heading on the canvas's ground frame) sees of
    a top-down canvas (rows: forward from CANVAS_X[1] down, columns: left to right)."""
    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    car_to_ground = np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])
    to_canvas = np.linalg.inv(_canvas_to_ground()) @ car_to_ground @ camera.image_to_ground(
        width, height)
    out = cv2.warpPerspective(canvas, to_canvas, (width, height),
                              flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=sky)
    # rows at or above the horizon map behind the camera: paint them as sky
    v = np.arange(height, dtype=np.float64)
    w = camera.image_to_ground(width, height)[2] @ np.stack(
        [np.full_like(v, width / 2), v, np.ones_like(v)])
    out[w <= 1e-6] = sky
    return out


def ground_canvas(seed: int = 0) -> np.ndarray:
    """Plain textured ground (no road): smooth noise at two scales plus grain."""
    rng = np.random.default_rng(seed)
    h = int((CANVAS_X[1] - CANVAS_X[0]) / CANVAS_RES)
    w = int(2 * CANVAS_Y / CANVAS_RES)
    big = cv2.resize(rng.standard_normal((h // 40, w // 40)).astype(np.float32), (w, h),
                     interpolation=cv2.INTER_CUBIC)
    small = cv2.resize(rng.standard_normal((h // 6, w // 6)).astype(np.float32), (w, h),
                       interpolation=cv2.INTER_LINEAR)
    g = 110 + 18 * big + 14 * small
    return np.clip(g, 0, 255).astype(np.uint8)


def road_canvas(track_pos: float, angle: float, half_width: float = 5.0, seed: int = 0,
                dashed: bool = True, road_value: int = 62, lines: bool = True) -> np.ndarray:
    """Ground canvas with a straight road: the car (at the canvas origin, facing +x) sits
    `track_pos` half widths left of the road centre, heading `angle` rad left of the road."""
    g = ground_canvas(seed)
    d = np.array([math.cos(-angle), math.sin(-angle)])  # road direction in the car frame
    n = np.array([-d[1], d[0]])  # road's left normal
    c0 = -track_pos * half_width * n

    def px(p: np.ndarray) -> np.ndarray:
        cols = (CANVAS_Y - p[:, 1]) / CANVAS_RES
        rows = (CANVAS_X[1] - p[:, 0]) / CANVAS_RES
        return np.round(np.stack([cols, rows], axis=1) * 16).astype(np.int32)

    s = np.array([-60.0, 120.0])

    def band(off0: float, off1: float, value: int) -> None:
        quad = np.array([c0 + s[0] * d + off0 * n, c0 + s[1] * d + off0 * n,
                         c0 + s[1] * d + off1 * n, c0 + s[0] * d + off1 * n])
        cv2.fillConvexPoly(g, px(quad), value, cv2.LINE_AA, 4)

    band(-half_width, half_width, road_value)
    if not lines:
        return g
    for off in (-(half_width - 0.35), half_width - 0.35):
        band(off - 0.2, off + 0.2, 235)
    if dashed:
        for k in range(-7, 14):
            a, b = 9.0 * k, 9.0 * k + 3.0
            quad = np.array([c0 + a * d - 0.2 * n, c0 + b * d - 0.2 * n,
                             c0 + b * d + 0.2 * n, c0 + a * d + 0.2 * n])
            cv2.fillConvexPoly(g, px(quad), 235, cv2.LINE_AA, 4)
    return g
