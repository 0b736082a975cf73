"""`PixelChangeSpeed`: how fast the ground moves under the camera, from consecutive frames.

Corners of the ground region are tracked into the previous frame with pyramidal
Lucas–Kanade flow, started from where the last motion predicts them, so fast motion costs no
larger search. Both ends of every track are then placed on the ground through the
inverse-perspective homography, where the ground is rigid: one rotation and translation fit
all tracks, the translation being the car's displacement in metres and the rotation its yaw.
Tracking runs on the image itself rather than on a resampled bird's-eye raster because a
raster finer than the image repeats each image pixel, and the kinks of that interpolation
are a pattern fixed to the view that trackers lock onto.

Each track is weighted by its structure tensor carried onto the ground by the homography's
Jacobian: a track along a straight line only counts across it (the aperture problem), and a
distant track, where a pixel spans metres, counts for little. The image is z-scored and
locally contrast-stretched first, which cancels brightness and contrast changes and keeps
the faint grain of asphalt alive through the 8-bit tracker. Where too little can be tracked,
the mean absolute change of the z-scored ground (frame differencing) stands in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .geometry import SIM_CHASE, BirdsEye, GroundCamera, GroundGrid, ViewMask, normalise, prepare

CONTROL_DT = 0.1  # s between frames in the sim (physics_dt 0.02 × action_repeat 5)


@dataclass(frozen=True)
class SpeedCalibration:
    """m/s = flow_scale · v + flow_bias, v the geometric speed (metres per frame / dt,
    carried from the middle of the frame interval to its end); the frame-difference fallback
    is m/s = change_scale · change + change_bias. Plain numbers, fit with `fit_linear`."""

    flow_scale: float = 1.0
    flow_bias: float = 0.0
    change_scale: float = 50.0  # the sim's order of magnitude; refit for a game
    change_bias: float = 0.0


@dataclass(frozen=True)
class SpeedEstimate:
    speed: float  # m/s (calibrated), or metres per frame / dt without a calibration
    raw: float  # metres the ground moved since the last frame (flow), or the change value
    yaw: float  # rad turned since the last frame, positive = left
    change: float  # mean |Δz| over the ground: frame differencing
    tracked: int  # tracks that agreed with the fitted motion
    from_flow: bool  # False when the frame-difference fallback gave `speed`
    motion: tuple[float, float] = (0.0, 0.0)  # the car's (forward, left) m since the last frame


def fit_linear(x: np.ndarray, y: np.ndarray, through_origin: bool = False
               ) -> tuple[float, float]:
    """Least-squares (scale, bias) of y ≈ scale·x + bias (bias 0 `through_origin`)."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if through_origin:
        return float((x * y).sum() / max(float((x * x).sum()), 1e-12)), 0.0
    sol, *_ = np.linalg.lstsq(np.c_[x, np.ones(len(x))], y, rcond=None)
    return float(sol[0]), float(sol[1])


def _rot(yaw: float) -> np.ndarray:
    """Right-multiplying row vectors by this rotates them by +yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s], [-s, c]])


class PixelChangeSpeed:
    """Speed (and yaw) from a stream of gray frames at working size.

    Args:
        camera: ground model of the view (see `geometry`).
        mask: HUD rectangles and car body excluded from the view.
        dt: seconds between frames.
        calibration: coefficients to m/s, or None for the plain geometric m/s.
        max_ahead: metres ahead of the car's centre beyond which ground is not tracked
            (a pixel there spans too much ground to time it).
        max_features, min_tracks: corners tracked per frame; fewer agreeing tracks than
            `min_tracks` hands over to frame differencing.
        work_width: frames wider than this are scaled down to it first.
    """

    def __init__(self, camera: GroundCamera = SIM_CHASE, mask: ViewMask | None = None,
                 dt: float = CONTROL_DT, calibration: SpeedCalibration | None = None,
                 max_ahead: float = 14.0, max_features: int = 160,
                 min_tracks: int = 10, work_width: int = 128) -> None:
        if dt <= 0:
            raise ValueError(f"dt must be positive, got {dt}")
        self.camera, self.mask = camera, mask or ViewMask()
        self.dt, self.calibration = dt, calibration
        self.max_ahead, self.work_width = max_ahead, int(work_width)
        self.max_features, self.min_tracks = max_features, min_tracks
        self.win = 11  # LK window, pixels
        self.levels = 1  # pyramid levels above the image: coarse levels see only the static
        # borders of the mask and the horizon, which pull every track to zero
        self.rounds = 2  # warp-and-track rounds per frame
        self.still = 0.97  # ... and the (higher) one when the start motion is about rest
        self.relock = 0.75  # correlation under which the start motion is searched for
        # the start grid when the last motion does not line the frames up: forward steps
        # (m per frame) × turns (rad per frame)
        self.sweep = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5)
        self.turns = (0.0, -0.03, 0.03, -0.07, 0.07, -0.12, 0.12)
        self.min_corner = 0.15  # smaller/larger tensor eigenvalue ratio of a usable corner
        self._views: dict[tuple[int, int], tuple[BirdsEye, np.ndarray, np.ndarray]] = {}
        self.reset()

    def reset(self) -> None:
        self._prev: np.ndarray | None = None
        self._prev_z: np.ndarray | None = None
        self._motion = (0.0, np.zeros(2))  # last (yaw, displacement): the next prediction
        self._last_v: float | None = None  # last flow speed, m/s

    def _view(self, width: int, height: int) -> tuple[BirdsEye, np.ndarray, np.ndarray]:
        key = (width, height)
        if key not in self._views:
            grid = GroundGrid(-10.0, self.max_ahead, 12.0, 0.25)
            be = BirdsEye(self.camera, width, height, grid, self.mask)
            ground = (be.excluded == 0).astype(np.uint8)
            v, u = np.mgrid[0:height, 0:width].astype(np.float64)
            x, _ = be.pixels_to_ground(u, v)
            # features keep the tracking window inside the ground and off the masked body
            r = self.win // 2 + 1
            feat = cv2.erode(ground, np.ones((2 * r + 1, 2 * r + 1), np.uint8))
            feat[~(x < self.max_ahead)] = 0
            self._views[key] = (be, ground.astype(bool), feat)
        return self._views[key]

    def update(self, frame: np.ndarray) -> SpeedEstimate:
        """The motion between the previous frame and this one (zero for the first frame);
        `frame` is HxW gray or HxWx3 RGB uint8 of any size."""
        gray = prepare(frame, self.work_width)
        be, ground, feat = self._view(gray.shape[1], gray.shape[0])
        z = normalise(gray, ground)
        z[~ground] = 0.0
        u8 = _local_contrast(z, ground, sigma=2.5)
        prev, prev_z = self._prev, self._prev_z
        self._prev, self._prev_z = u8, z
        if prev is None or prev_z is None or prev.shape != u8.shape:
            self._motion = (0.0, np.zeros(2))
            self._last_v = None
            return SpeedEstimate(0.0, 0.0, 0.0, 0.0, 0, False)
        change = float(np.abs(z - prev_z)[ground].mean())
        got = self._flow(prev, u8, be, feat)
        if got is not None:
            yaw, disp, n = got
            self._motion = (yaw, disp)
            raw = float(np.hypot(*disp))
            v = raw / self.dt
            # the flow times the middle of the frame interval; the frame shows its end
            v_end = v + 0.5 * (v - self._last_v) if self._last_v is not None else v
            self._last_v = v
            cal = self.calibration
            speed = max(0.0, v_end if cal is None else cal.flow_scale * v_end + cal.flow_bias)
            return SpeedEstimate(speed, raw, yaw, change, n, True,
                                 (float(disp[0]), float(disp[1])))
        self._motion = (0.0, np.zeros(2))
        self._last_v = None
        cal = self.calibration or SpeedCalibration()
        speed = max(0.0, cal.change_scale * change + cal.change_bias)
        return SpeedEstimate(speed, change, 0.0, change, 0, False)

    # -- flow ----------------------------------------------------------------------------
    def _flow(self, prev: np.ndarray, cur: np.ndarray, be: BirdsEye, feat: np.ndarray):
        """(yaw, displacement of the car in the previous car frame, tracks) or None."""
        pts = cv2.goodFeaturesToTrack(cur, self.max_features, 0.01, 3, mask=feat, blockSize=5)
        if pts is None or len(pts) < self.min_tracks:
            return None
        p_cur = pts.reshape(-1, 2).astype(np.float64)
        tensor, ratio = _tensors(cur, p_cur, self.win)
        corner = ratio > self.min_corner
        if corner.sum() >= self.min_tracks:
            p_cur, tensor = p_cur[corner], tensor[corner]
        g_cur = np.stack(be.pixels_to_ground(p_cur[:, 0], p_cur[:, 1]), axis=1)
        sel = feat > 0
        blur_cur = cv2.GaussianBlur(cur, (0, 0), 1.0)
        blur_prev = cv2.GaussianBlur(prev, (0, 0), 1.0)
        best, best_score = None, -1.0
        # from the last motion first; from rest and a sweep of forward steps when that does
        # not line the frames up (after a reset, a crash or a failed frame)
        for start in self._starts(blur_prev, blur_cur, be, sel):
            fit = self._refine(prev, cur, be, p_cur, g_cur, tensor, start)
            if fit is None:
                continue
            sc = self._score(blur_prev, blur_cur, be, sel, (fit[0], fit[1]))
            if sc > best_score:
                best, best_score = fit, sc
            # a moving prediction that lines the frames up is trusted; at rest the view
            # correlates well with itself anyway, so only a near-perfect match ends the
            # search there
            moving = abs(start[0]) > 0.01 or float(np.hypot(*start[1])) > 0.2
            if best_score >= (self.relock if moving else self.still):
                break
        return best

    def _refine(self, prev, cur, be, p_cur, g_cur, tensor, motion):
        fit = None
        for _ in range(self.rounds):
            # the previous frame seen through the motion so far: only a small residual is
            # left to track, and the perspective change of near ground is undone
            h = self._homography(be, *motion)
            warped = cv2.warpPerspective(prev, h, (cur.shape[1], cur.shape[0]),
                                         flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                         borderMode=cv2.BORDER_CONSTANT, borderValue=128)
            p_w, st, _ = cv2.calcOpticalFlowPyrLK(
                cur, warped, p_cur.astype(np.float32), None, winSize=(self.win, self.win),
                maxLevel=self.levels,
                criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01))
            p_w = p_w.reshape(-1, 2).astype(np.float64)
            hp = np.c_[p_w, np.ones(len(p_w))] @ h.T
            p_prev = hp[:, :2] / hp[:, 2:3]
            new = self._fit(g_cur, p_prev, st.reshape(-1) == 1, be, tensor, motion)
            if new is None:
                break
            fit = new
            motion = (fit[0], fit[1])
        return fit

    def _score(self, prev, cur, be, sel, motion) -> float:
        """Correlation of this frame with the last one seen through `motion`."""
        h = self._homography(be, *motion)
        w = cv2.warpPerspective(prev, h, (cur.shape[1], cur.shape[0]),
                                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=128)
        a = cur[sel].astype(np.float32) - 128.0
        b = w[sel].astype(np.float32) - 128.0
        return float((a * b).sum() / math.sqrt(float((a * a).sum() * (b * b).sum()) + 1e-6))

    def _starts(self, prev, cur, be, sel):
        yield self._motion
        # a coarse grid of steps and turns, by correlation: the best few are refined
        cands = [(yaw, np.array([st, 0.0])) for st in self.sweep for yaw in self.turns]
        scores = np.array([self._score(prev, cur, be, sel, m) for m in cands])
        for i in np.argsort(scores)[::-1][:3]:
            yield cands[int(i)]

    def _homography(self, be: BirdsEye, yaw: float, d: np.ndarray) -> np.ndarray:
        """Image→image map of a static ground point from the current to the previous frame
        for a car that moved by `d` (previous car frame) and turned by `yaw`."""
        c, s = math.cos(yaw), math.sin(yaw)
        m = np.array([[c, -s, d[0]], [s, c, d[1]], [0.0, 0.0, 1.0]])
        return np.linalg.inv(be.to_ground) @ m @ be.to_ground

    def _fit(self, g_cur, p_prev, good, be, tensor, motion):
        """Rigid motion by Gauss–Newton on tensor-weighted track residuals, with Cauchy
        weights against bad tracks: (yaw, translation, inliers) or None."""
        h, w = be.excluded.shape
        xi, yi = np.round(p_prev[:, 0]).astype(int), np.round(p_prev[:, 1]).astype(int)
        keep = good & (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
        keep[keep] = be.excluded[yi[keep], xi[keep]] == 0
        if keep.sum() < self.min_tracks:
            return None
        a = g_cur[keep]
        b = np.stack(be.pixels_to_ground(p_prev[keep, 0], p_prev[keep, 1]), axis=1)
        # image-pixel precision carried onto the ground: G = Jᵀ·T·J, J the Jacobian of the
        # ground→image map where the track was measured (about where it is now)
        jac = _jacobian(np.linalg.inv(be.to_ground), a)
        g = np.einsum("nki,nkl,nlj->nij", jac, tensor[keep], jac)
        yaw, t = float(motion[0]), np.array(motion[1], np.float64)
        wt = np.ones(len(a))
        for it in range(8):
            ra = a @ _rot(yaw)
            e = b - ra - t
            jm = np.zeros((len(a), 2, 3))
            jm[:, 0, 0], jm[:, 1, 0] = -ra[:, 1], ra[:, 0]
            jm[:, 0, 1] = jm[:, 1, 2] = 1.0
            m = g * wt[:, None, None]
            lhs = np.einsum("nki,nkl,nlj->ij", jm, m, jm) + 1e-6 * np.eye(3)
            rhs = np.einsum("nki,nkl,nl->i", jm, m, e)
            step = np.linalg.solve(lhs, rhs)
            yaw += float(step[0])
            t = t + step[1:]
            e = b - a @ _rot(yaw) - t
            r = np.sqrt(np.einsum("ni,nij,nj->n", e, g, e))  # in image pixels
            scale = max(1.4826 * float(np.median(r)), 0.15)
            if it >= 1:
                wt = 1.0 / (1.0 + (r / (2.0 * scale)) ** 2)  # Cauchy: far outliers fade out
        inl = int((r < max(3 * scale, 0.5)).sum())
        if inl < self.min_tracks:
            return None
        return yaw, t, inl


def _local_contrast(z: np.ndarray, valid: np.ndarray, sigma: float, floor: float = 0.15
                    ) -> np.ndarray:
    """8-bit image with every neighbourhood stretched to the same contrast."""
    m = valid.astype(np.float32)
    den = cv2.GaussianBlur(m, (0, 0), sigma) + 1e-3
    hp = z - cv2.GaussianBlur(z * m, (0, 0), sigma) / den
    var = cv2.GaussianBlur(hp * hp * m, (0, 0), sigma) / den
    # the floor keeps flat patches flat: stretched, their rounding noise looks like corners
    out = hp / np.sqrt(var + floor * floor)
    out[~valid] = 0.0
    return cv2.convertScaleAbs(np.clip(out, -3.0, 3.0), alpha=40.0, beta=128.0)


def _tensors(img: np.ndarray, pts: np.ndarray, win: int) -> tuple[np.ndarray, np.ndarray]:
    """Trace-normalised structure tensors (N, 2, 2) in image axes at the features, and the
    ratio of their eigenvalues (1 for a corner, 0 for a straight edge)."""
    f = img.astype(np.float32)
    gx = cv2.Sobel(f, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(f, cv2.CV_32F, 0, 1, ksize=3)
    k = (win, win)
    xi = np.clip(np.round(pts[:, 0]).astype(int), 0, img.shape[1] - 1)
    yi = np.clip(np.round(pts[:, 1]).astype(int), 0, img.shape[0] - 1)
    xx = cv2.blur(gx * gx, k)[yi, xi].astype(np.float64)
    yy = cv2.blur(gy * gy, k)[yi, xi].astype(np.float64)
    xy = cv2.blur(gx * gy, k)[yi, xi].astype(np.float64)
    tr = np.maximum(xx + yy, 1e-6)
    lam_min = 0.5 * (tr - np.sqrt(np.maximum((xx - yy) ** 2 + 4 * xy * xy, 0.0)))
    t = np.empty((len(pts), 2, 2))
    t[:, 0, 0], t[:, 1, 1], t[:, 0, 1], t[:, 1, 0] = xx, yy, xy, xy
    return t / tr[:, None, None] + 0.02 * np.eye(2), lam_min / np.maximum(tr - lam_min, 1e-6)


def _jacobian(inv: np.ndarray, g: np.ndarray) -> np.ndarray:
    """∂(u, v)/∂(x, y) of the ground→image homography at ground points (N, 2, 2)."""
    p = np.c_[g, np.ones(len(g))] @ inv.T
    w = p[:, 2]
    out = np.empty((len(g), 2, 2))
    for i in range(2):
        for j in range(2):
            out[:, i, j] = (inv[i, j] * w - p[:, i] * inv[2, j]) / (w * w)
    return out
