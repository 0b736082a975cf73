"""`LaneDetector`: the car's place on the road (lateral offset, heading) from one frame.

The frame is warped onto the ground (bird's-eye), where painted lines have a known width and
spacing whatever their distance, and its markings are found there (`marks`): paint pixels,
and edges with the direction of their gradient. The road model is the known pattern across
the road — paint lines at fixed offsets, and the inner edges of the edge lines, where the
road surface meets the paint — along a centre line that bends with constant curvature. It
is found by a search over heading and curvature in which every mark votes, through a
histogram of its across-road coordinate, for the lateral positions the pattern could have,
and then refined by robust least squares on the marks that belong to it. A dark road band
between the lines and lighter verges outside settles which line is which when only some are
visible. The confidence says how much of the pattern was found and how well it fits, so a
frame with no road gives a low confidence rather than a guess.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .geometry import SIM_CHASE, BirdsEye, GroundCamera, GroundGrid, ViewMask, prepare
from .marks import MarkFinder, Marks, MarkSettings

SIM_LINE_OFFSETS = (-4.65, 0.0, 4.65)  # the sim paints edge lines 0.35 m inside each edge
LANE_GRID = GroundGrid(x_min=-6.0, x_max=24.0, y_max=14.0, res=0.15)


@dataclass(frozen=True)
class RoadModel:
    """What a road looks like from above: width, painted lines and surface edges.

    `line_offsets` are metres from the road centre (left positive), `line_weights` how much
    each line is trusted (a dashed line shows a third of the time). `edges` are (offset,
    side) pairs where the brightness steps up towards `side` (+1 left, −1 right); by default
    the inner edges of the outermost lines. `contrast` says whether the road surface is
    "darker" or "brighter" than the verge, or None where it is not.
    """

    half_width: float = 5.0
    line_offsets: tuple[float, ...] = SIM_LINE_OFFSETS
    line_weights: tuple[float, ...] = (1.0, 0.6, 1.0)
    line_width: float = 0.5
    edges: tuple[tuple[float, int], ...] | None = None
    edge_weight: float = 0.6
    contrast: str | None = "darker"

    def __post_init__(self) -> None:
        if len(self.line_offsets) != len(self.line_weights):
            raise ValueError("RoadModel: line_offsets and line_weights must have the same "
                             "length")
        if not self.line_offsets and not self.edges:
            raise ValueError("RoadModel: give at least one line or one edge")
        if self.contrast not in (None, "darker", "brighter"):
            raise ValueError(f"RoadModel.contrast must be None, 'darker' or 'brighter', got "
                             f"{self.contrast!r}")
        if self.half_width <= 0:
            raise ValueError(f"RoadModel.half_width must be positive, got {self.half_width}")

    def edge_list(self) -> tuple[tuple[float, int], ...]:
        if self.edges is not None:
            return tuple((float(o), int(np.sign(sd))) for o, sd in self.edges)
        out = []
        if self.line_offsets and max(self.line_offsets) > 0:
            o = max(self.line_offsets)
            out.append((o - self.line_width / 2, 1))
        if self.line_offsets and min(self.line_offsets) < 0:
            o = min(self.line_offsets)
            out.append((o + self.line_width / 2, -1))
        return tuple(out)


@dataclass(frozen=True)
class LaneEstimate:
    """One frame's lane fit. `track_pos`: +1 at the left edge, −1 at the right; `angle`: car
    heading minus road heading (rad, positive = pointing left), in (−π/2, π/2]; `curvature`:
    1/m, positive = bending left; `confidence` in [0, 1]; `lines`/`edges`: found."""

    track_pos: float
    angle: float
    curvature: float
    confidence: float
    lines: int
    edges: int
    residual: float  # m, robust RMS distance of marks from the fitted curves
    contrast: float  # verge minus road brightness in z units (sign per RoadModel.contrast)

    @staticmethod
    def none() -> LaneEstimate:
        return LaneEstimate(0.0, 0.0, 0.0, 0.0, 0, 0, math.inf, 0.0)


@dataclass(frozen=True)
class LaneSettings:
    """Search and scoring knobs (defaults suit the sim at 128 px and most chase views)."""

    marks: MarkSettings = MarkSettings()
    max_points: int = 300  # marks of each kind used in the global search
    angle_step_deg: float = 5.0
    curvatures: tuple[float, ...] = (-0.08, -0.045, -0.02, 0.0, 0.02, 0.045, 0.08)
    fit_range: tuple[float, float] = (-6.0, 18.0)  # metres along the road used in the fit
    bin_m: float = 0.2
    centre_range: float = 16.0  # |road centre| searched, m from the car
    inlier_m: float = 0.6
    facing: float = 0.7  # |cos| between an edge's gradient and the road normal
    starts: int = 3  # distinct search results refined at most ...
    convincing: float = 0.7  # ... until one fits with this confidence
    iterations: int = 5  # Gauss–Newton steps per start

    def __post_init__(self) -> None:
        if isinstance(self.marks, dict):  # as a game profile's YAML gives it
            object.__setattr__(self, "marks", MarkSettings(**self.marks))
    min_extent: float = 4.0  # m along the road the fitted marks must span, twice for full


class _Points:
    """Paint and edge marks as one set, for the fit (edges' gradient, zero for paint)."""

    def __init__(self, m: Marks) -> None:
        self.x, self.y, self.w = np.r_[m.x, m.ex], np.r_[m.y, m.ey], np.r_[m.w, m.ew]
        self.is_edge = np.r_[np.zeros(len(m.x), bool), np.ones(len(m.ex), bool)]
        self.gx = np.r_[np.zeros(len(m.x)), m.egx]
        self.gy = np.r_[np.zeros(len(m.x)), m.egy]


def _rotate(x: np.ndarray, y: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Car-frame points → road-frame (u along, v across) for each candidate heading θ."""
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    return x[None] * c + y[None] * s, -x[None] * s + y[None] * c


class LaneDetector:
    """Lateral offset, heading and confidence from one frame.

    Args:
        camera: the ground model (see `geometry`); default the sim's chase camera.
        road: the road's width, lines and edges.
        mask: HUD rectangles and car body excluded from the view.
        grid: the bird's-eye raster marks are found on.
        settings: search and scoring knobs.
        work_width: frames wider than this are scaled down to it first.
    """

    def __init__(self, camera: GroundCamera = SIM_CHASE, road: RoadModel | None = None,
                 mask: ViewMask | None = None, grid: GroundGrid | None = None,
                 settings: LaneSettings | None = None, work_width: int = 128) -> None:
        self.camera, self.work_width = camera, int(work_width)
        self.road = road or RoadModel()
        self.mask = mask or ViewMask()
        self.grid = grid or LANE_GRID
        self.settings = settings or LaneSettings()
        self.marks = MarkFinder(self.grid, self.settings.marks)
        self._views: dict[tuple[int, int], BirdsEye] = {}
        self._coarse_pts: dict[int, tuple | None] = {}
        step = max(float(self.settings.angle_step_deg), 0.5)
        self._thetas = np.radians(np.arange(-90.0, 90.0, step))
        edges = self.road.edge_list()
        # every curve of the model: paint lines (side 0), then edges (side ±1)
        self._offs = np.array(list(self.road.line_offsets) + [o for o, _ in edges], float)
        self._wts = np.array(list(self.road.line_weights) + [self.road.edge_weight] * len(edges))
        self._side = np.array([0] * len(self.road.line_offsets) + [sd for _, sd in edges])

    def view(self, width: int, height: int) -> BirdsEye:
        key = (width, height)
        if key not in self._views:
            self._views[key] = BirdsEye(self.camera, width, height, self.grid, self.mask)
        return self._views[key]

    def detect(self, frame: np.ndarray) -> LaneEstimate:
        """Fit the road model to one frame (HxW gray or HxWx3 RGB uint8, any size)."""
        gray = prepare(frame, self.work_width)
        be = self.view(gray.shape[1], gray.shape[0])
        z = self.marks.ground_view(gray, be)
        m = self.marks.find(z, be)
        if len(m.x) + len(m.ex) < 20:
            return LaneEstimate.none()
        pts = _Points(m)
        best = None
        # a near-straight view bends either way with a small change of heading: refine
        # further distinct starts while the fit is not convincing, keep the most confident
        for start in self._search(m, z, be):
            theta, k, c, resid, found, support = self._refine(pts, m, *start)
            contrast = self._contrast(z, be, theta, k, c)
            conf = self._confidence(found, support, resid, contrast)
            if best is None or conf > best[-1]:
                best = (theta, k, c, resid, found, contrast, conf)
            if best[-1] >= self.settings.convincing:
                break
        theta, k, c, resid, found, contrast, conf = best
        n_lines = int(sum(found[self._side == 0]))
        return LaneEstimate(float(-c / self.road.half_width), float(-theta), float(k),
                            float(conf), n_lines, int(sum(found)) - n_lines, float(resid),
                            float(contrast))

    # -- search --------------------------------------------------------------------------
    def _subsample(self, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
        s = self.settings
        rng = np.random.default_rng(len(arrays[0]))  # the same frame, the same sample
        x = arrays[0]
        near = (x >= s.fit_range[0] - 2) & (x <= s.fit_range[1] + 4)
        out = tuple(a[near] for a in arrays)
        if len(out[0]) > s.max_points:
            pick = rng.choice(len(out[0]), s.max_points, replace=False)
            out = tuple(a[pick] for a in out)
        return out

    def _search(self, m: Marks, z, be) -> list[tuple[float, float, float]]:
        """Distinct (θ, k, c) starts, best first."""
        s = self.settings
        nk, nt = len(s.curvatures), len(self._thetas)
        ks = np.asarray(s.curvatures)
        px, py, pw = self._subsample(m.x, m.y, m.w)
        ex, ey, ew, egx, egy = self._subsample(m.ex, m.ey, m.ew, m.egx, m.egy)
        xs, ys = np.r_[px, ex], np.r_[py, ey]
        u1, v1 = _rotate(xs, ys, self._thetas)
        # channel of each mark per heading: 0 paint, 1 edge brighter to the left, 2 right
        dn = -egx[None] * np.sin(self._thetas)[:, None] + egy[None] * np.cos(
            self._thetas)[:, None]
        chan = np.c_[np.zeros((nt, len(px)), int), np.where(dn > s.facing, 1, np.where(
            dn < -s.facing, 2, -1))]
        # far marks are blurred and bent by curvature: trust the near field more
        wt1 = np.r_[pw, ew][None] / (1.0 + (np.maximum(u1, 0) / 12.0) ** 2)
        wt1 = np.where((u1 > s.fit_range[0] - 2) & (u1 < s.fit_range[1] + 4) & (chan >= 0),
                       wt1, 0.0)
        u = np.repeat(u1, nk, axis=0)
        v = np.repeat(v1, nk, axis=0) - 0.5 * np.tile(ks, nt)[:, None] * u * u
        centre, score = self._comb(v, np.repeat(wt1, nk, axis=0),
                                   np.repeat(np.maximum(chan, 0), nk, axis=0))
        thetas, kk = np.repeat(self._thetas, nk), np.tile(ks, nt)
        top = float(score.max())
        starts: list[tuple[float, float, float]] = []
        for i in np.argsort(-score)[:24]:
            if score[i] < 0.6 * top or len(starts) == s.starts:
                break
            cand = (float(thetas[i]), float(kk[i]), float(centre[i]))
            if all(abs(math.remainder(cand[0] - t, math.pi)) > 0.09 or abs(cand[1] - q) > 0.02
                   or abs(cand[2] - cc) > 1.0 for t, q, cc in starts):
                starts.append(cand)
        # the dark band between the lines breaks ties between patterns shifted by a line
        bonus = [1.0 + 0.5 * max(0.0, self._contrast(z, be, *st)) for st in starts]
        order = np.argsort(-np.asarray(bonus) * np.array(
            [score[np.flatnonzero((thetas == st[0]) & (kk == st[1]))[0]] for st in starts]))
        return [starts[i] for i in order]

    def _comb(self, v: np.ndarray, w: np.ndarray, chan: np.ndarray):
        """Per hypothesis row: the road-centre position whose pattern collects the most
        marks, and that score."""
        s = self.settings
        nb = int(round(2 * (s.centre_range + np.abs(self._offs).max() + 2) / s.bin_m))
        half = nb * s.bin_m / 2
        idx = np.floor((v + half) / s.bin_m).astype(np.int64)
        ok = (idx >= 0) & (idx < nb) & (w > 0)
        rows = np.broadcast_to(np.arange(v.shape[0])[:, None], v.shape)
        flat = ((rows * 3 + chan) * nb + idx)[ok]
        hist = np.bincount(flat, w[ok], v.shape[0] * 3 * nb).reshape(v.shape[0], 3, nb)
        # a mark may sit a bin or two off its curve: blur the histograms by the line width
        r = max(1, int(round(self.road.line_width / s.bin_m)))
        kern = (np.ones((1, 2 * r + 1)) / (2 * r + 1)).astype(np.float32)
        hist = cv2.filter2D(hist.reshape(-1, nb).astype(np.float32), -1, kern,
                            borderType=cv2.BORDER_CONSTANT).reshape(hist.shape)
        centres = np.arange(nb) * s.bin_m - half + s.bin_m / 2
        ci = np.flatnonzero(np.abs(centres) <= s.centre_range)
        score = np.zeros((v.shape[0], len(ci)), np.float32)
        for off, wt, side in zip(self._offs, self._wts, self._side, strict=True):
            j = ci + int(round(off / s.bin_m))
            inside = (j >= 0) & (j < nb)
            ch = 0 if side == 0 else (1 if side > 0 else 2)
            # square roots: one dense blob cannot stand in for the whole pattern
            score[:, inside] += wt * np.sqrt(hist[:, ch, j[inside]])
        best = score.argmax(axis=1)
        return centres[ci[best]], score[np.arange(v.shape[0]), best]

    # -- refinement ----------------------------------------------------------------------
    def _refine(self, p: _Points, m: Marks, theta: float, k: float, c: float):
        """Gauss–Newton with Huber weights on (θ, c, k) over the marks near the curves."""
        s, offs = self.settings, self._offs
        x, y, w, is_edge = p.x, p.y, p.w, p.is_edge
        found = np.zeros(len(offs), bool)
        resid = math.inf
        idx = np.arange(len(x))
        for it in range(s.iterations):
            ct, st = math.cos(theta), math.sin(theta)
            u, v = x * ct + y * st, -x * st + y * ct
            dn = -p.gx * st + p.gy * ct
            side = np.where(dn > s.facing, 1, np.where(dn < -s.facing, -1, 9))
            # paint goes with lines, an edge with the edges its gradient faces like
            allowed = np.where(self._side[:, None] == 0, ~is_edge[None],
                               is_edge[None] & (self._side[:, None] == side[None]))
            kj = k / np.maximum(1.0 - k * offs, 0.2)  # parallel curves bend less outside
            d = v[None] - (c + offs[:, None] + 0.5 * kj[:, None] * u[None] ** 2)
            d = np.where(allowed, d, np.inf)
            j = np.abs(d).argmin(axis=0)
            r = d[j, idx]
            tol = s.inlier_m if it >= 2 else 2 * s.inlier_m
            sel = (np.abs(r) < tol) & (u > s.fit_range[0]) & (u < s.fit_range[1])
            if sel.sum() < 10:
                return theta, k, c, math.inf, found & False, 0.0
            rr, uu, vv, jj = r[sel], u[sel], v[sel], j[sel]
            wt = w[sel] / (1.0 + (np.maximum(uu, 0) / 12.0) ** 2)
            wt = wt * np.minimum(1.0, 0.25 / np.maximum(np.abs(rr), 1e-6)) * self._wts[jj]
            # residual r = v − c − o − k_j u²/2, k_j = k / (1 − k o): its θ, c, k slopes
            dk = 1.0 / np.maximum(1.0 - k * offs[jj], 0.2) ** 2
            jac = np.stack([-uu - kj[jj] * uu * vv, -np.ones_like(uu), -0.5 * uu * uu * dk],
                           axis=1)
            a = jac * wt[:, None]
            h = a.T @ jac + np.diag([1e-3, 1e-3, 1e2])  # curvature is weakly seen: damp it
            step = -np.linalg.solve(h, a.T @ rr)
            theta += float(np.clip(step[0], -0.1, 0.1))
            c += float(np.clip(step[1], -1.0, 1.0))
            k = float(np.clip(k + step[2], -0.1, 0.1))
            resid = float(np.sqrt(np.sum(wt * rr * rr) / max(np.sum(wt), 1e-9)))
        # a curve counts when its marks run along a stretch of road, not a blob
        found = np.array([(jj == i).sum() >= 8 and np.ptp(uu[jj == i]) > 2.5
                          for i in range(len(offs))])
        share = self._share(m, theta, k, c)
        support = float(self._wts[found].sum()) * min(1.0, max(0.0, (share - 0.25) / 0.35))
        # heading is only as good as the stretch of road the marks cover
        lo, hi = np.percentile(uu, [5, 95])
        support *= min(1.0, max(0.0, (hi - lo - s.min_extent) / s.min_extent))
        return math.remainder(theta, math.pi), k, c, resid, found, support

    def _share(self, m: Marks, theta: float, k: float, c: float) -> float:
        """Of the marks on the road band, the share on the model's curves: near 1 for a
        road, small for noise or texture that merely happens to line up somewhere."""
        s = self.settings
        paint = bool((self._side == 0).any())
        x, y, w = (m.x, m.y, m.w) if paint else (m.ex, m.ey, m.ew)
        offs = self._offs[self._side == 0] if paint else self._offs[self._side != 0]
        ct, st = math.cos(theta), math.sin(theta)
        u = x * ct + y * st
        v = -x * st + y * ct - c - 0.5 * k * u * u
        band = (u > s.fit_range[0]) & (u < s.fit_range[1]) & (
            np.abs(v) < self.road.half_width + 0.5)
        on = band & (np.abs(v[None] - offs[:, None]).min(axis=0) < 0.5 * s.inlier_m)
        return float(w[on].sum() / max(float(w[band].sum()), 1e-9))

    def _contrast(self, z, be, theta, k, c) -> float:
        """Verge minus road mean brightness (z units, sign by the road model) around the
        hypothesis, measured on a coarse sample of the bird's-eye view."""
        if self.road.contrast is None:
            return 0.0
        pts = self._coarse(be)
        if pts is None:
            return 0.0
        gx, gy, vals = pts[0], pts[1], z[pts[2], pts[3]]
        ct, st = math.cos(theta), math.sin(theta)
        u = gx * ct + gy * st
        v = -gx * st + gy * ct - c - 0.5 * k * u * u
        hw = self.road.half_width
        near = (u > -6) & (u < 14)
        inside = near & (np.abs(v) < 0.8 * hw)
        outside = near & (np.abs(v) > 1.2 * hw) & (np.abs(v) < 2.2 * hw)
        if inside.sum() < 20 or outside.sum() < 20:
            return 0.0
        diff = float(vals[outside].mean() - vals[inside].mean())
        return diff if self.road.contrast == "darker" else -diff

    def _coarse(self, be: BirdsEye):
        """Ground coordinates and grid indices of every 0.4 m of the valid view, or None."""
        key = id(be)
        if key not in self._coarse_pts:
            step = max(1, int(round(0.4 / self.grid.res)))
            rows, cols = np.nonzero(be.valid[::step, ::step])
            rows, cols = rows * step, cols * step
            g = self.grid
            self._coarse_pts[key] = (g.x_max - (rows + 0.5) * g.res,
                                     g.y_max - (cols + 0.5) * g.res,
                                     rows, cols) if len(rows) else None
        return self._coarse_pts[key]

    def _confidence(self, found: np.ndarray, support: float, resid: float,
                    contrast: float) -> float:
        if not found.any() or not math.isfinite(resid):
            return 0.0
        share = min(1.0, support / (0.6 * float(self._wts.sum())))
        fit = math.exp(-((resid / 0.5) ** 2))  # lines are ~0.5 m wide: RMS ~0.2 m on a fit
        cue = 1.0 if self.road.contrast is None else min(1.0, max(0.0, 0.5 + contrast))
        single = 1.0 if found.sum() >= 2 else 0.5
        return float(np.clip(share * fit * cue * single, 0.0, 1.0))
