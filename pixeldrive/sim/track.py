"""Closed-loop race tracks: procedural generation from a seed, named tracks, geometry queries.

A track is a centre line sampled every ~1 m (uniform arc length), a fixed road width, and the
per-sample tangent, left normal and signed curvature. Generated tracks are built as a
star-shaped polygon whose corners are rounded with circular fillets, so the loop is closed and
free of self-intersection by construction and its straights, sweepers, S-bends and hairpins are
chosen directly rather than hoped for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

ROAD_WIDTH_M = 10.0  # two 5 m lanes
DIFFICULTIES = ("easy", "normal", "hard")
NAMED_TRACKS = ("circle", "oval", "classic")
MIRROR_PREFIX = "m"  # "m1005": track 1005 mirrored, its corners turned the other way


@dataclass(frozen=True)
class DifficultySpec:
    """Knobs of the generator for one difficulty level."""

    length_m: tuple[float, float]  # accepted centre-line length
    vertices: tuple[int, int]  # polygon corner count (inclusive range)
    tight_corners: int  # corners with a fillet radius at most `tight_radius`
    tight_radius: tuple[float, float]
    min_radius: float  # no fillet tighter than this
    min_straight_m: float  # straight left between two fillets


SPECS: dict[str, DifficultySpec] = {
    "easy": DifficultySpec((700, 1300), (5, 7), 0, (60, 90), 50.0, 30.0),
    "normal": DifficultySpec((1200, 3000), (7, 10), 2, (14, 25), 14.0, 25.0),
    "hard": DifficultySpec((1800, 3000), (9, 13), 4, (11, 20), 11.0, 20.0),
}


@dataclass
class Track:
    """A closed centre line with uniform sampling and precomputed geometry."""

    points: np.ndarray  # (N, 2) metres, world frame (x east, y north)
    half_width: float = ROAD_WIDTH_M / 2
    name: str = "track"
    seed: int | None = None
    difficulty: str | None = None
    tangents: np.ndarray = field(init=False)
    normals: np.ndarray = field(init=False)  # left of the direction of travel
    curvature: np.ndarray = field(init=False)  # signed, 1/m, positive = turning left
    headings: np.ndarray = field(init=False)
    ds: float = field(init=False)
    length: float = field(init=False)

    def __post_init__(self) -> None:
        self.points = np.ascontiguousarray(self.points, dtype=np.float64)
        n = len(self.points)
        seg = np.roll(self.points, -1, axis=0) - self.points
        self.length = float(np.linalg.norm(seg, axis=1).sum())
        self.ds = self.length / n
        # central differences on the closed loop
        d1 = (np.roll(self.points, -1, axis=0) - np.roll(self.points, 1, axis=0)) / (2 * self.ds)
        d2 = (np.roll(self.points, -1, axis=0) - 2 * self.points + np.roll(self.points, 1, axis=0))
        d2 /= self.ds**2
        speed = np.linalg.norm(d1, axis=1)
        self.tangents = d1 / speed[:, None]
        self.normals = np.stack([-self.tangents[:, 1], self.tangents[:, 0]], axis=1)
        self.curvature = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
        self.headings = np.arctan2(self.tangents[:, 1], self.tangents[:, 0])
        # plain-float copies: the per-step projection runs on these without numpy overhead
        self._px = self.points[:, 0].tolist()
        self._py = self.points[:, 1].tolist()
        self._tx = self.tangents[:, 0].tolist()
        self._ty = self.tangents[:, 1].tolist()

    @property
    def n(self) -> int:
        return len(self.points)

    @property
    def min_radius(self) -> float:
        return float(1.0 / max(np.abs(self.curvature).max(), 1e-9))

    def bounds(self, margin: float = 0.0) -> tuple[float, float, float, float]:
        lo = self.points.min(axis=0) - self.half_width - margin
        hi = self.points.max(axis=0) + self.half_width + margin
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def corners(self, max_radius: float = 60.0) -> list[tuple[int, float]]:
        """Contiguous stretches with radius under `max_radius`: (index of apex, apex radius)."""
        tight = np.abs(self.curvature) > 1.0 / max_radius
        if tight.all() or not tight.any():
            return [] if not tight.any() else [(int(np.abs(self.curvature).argmax()),
                                                self.min_radius)]
        start = int(np.argmin(tight))  # begin scanning on a non-corner sample
        out: list[tuple[int, float]] = []
        run: list[int] = []
        for k in range(self.n + 1):
            i = (start + k) % self.n
            if tight[i] and k < self.n:
                run.append(i)
            elif run:
                apex = max(run, key=lambda j: abs(self.curvature[j]))
                out.append((apex, float(1.0 / abs(self.curvature[apex]))))
                run = []
        return out

    # -- geometry queries ---------------------------------------------------------------
    def nearest_index(self, x: float, y: float, hint: int | None = None, window: int = 12) -> int:
        """Index of the centre-line sample nearest to (x, y).

        With a `hint` (the last index) only a window around it is searched, which is O(1) per
        step; a full search runs when no hint is given or the window's best is implausibly far.
        """
        if hint is not None:
            n, px, py = self.n, self._px, self._py
            best, best_d = hint, math.inf
            for k in range(-window, window + 1):
                i = (hint + k) % n
                d = (px[i] - x) ** 2 + (py[i] - y) ** 2
                if d < best_d:
                    best, best_d = i, d
            if best_d < (3 * self.half_width) ** 2:
                return best
        d2 = (self.points[:, 0] - x) ** 2 + (self.points[:, 1] - y) ** 2
        return int(np.argmin(d2))

    def project(self, x: float, y: float, hint: int | None = None) -> tuple[int, float, float]:
        """(nearest index, arc length s in [0, L), signed lateral offset in m, left positive)."""
        i = self.nearest_index(x, y, hint)
        dx, dy = x - self._px[i], y - self._py[i]
        tx, ty = self._tx[i], self._ty[i]
        along = dx * tx + dy * ty
        lateral = -dx * ty + dy * tx
        s = (i * self.ds + along) % self.length
        return i, s, lateral

    def heading_at(self, s: float) -> float:
        return float(self.headings[int(s / self.ds) % self.n])

    def point_at(self, s: float) -> tuple[float, float]:
        """Centre-line point at arc length s, linearly interpolated."""
        f = (s % self.length) / self.ds
        i = int(f) % self.n
        j = (i + 1) % self.n
        t = f - int(f)
        return (self._px[i] * (1 - t) + self._px[j] * t, self._py[i] * (1 - t) + self._py[j] * t)


# -- construction --------------------------------------------------------------------------
def _resample_closed(points: np.ndarray, ds: float = 1.0) -> np.ndarray:
    """Resample a closed polyline to uniform arc-length spacing close to `ds`."""
    closed = np.vstack([points, points[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    n = max(16, int(round(total / ds)))
    s = np.arange(n) * (total / n)
    return np.stack([np.interp(s, cum, closed[:, 0]), np.interp(s, cum, closed[:, 1])], axis=1)


def _smooth_closed(points: np.ndarray, sigma: float) -> np.ndarray:
    """Circular Gaussian smoothing (sigma in samples): softens curvature steps like a clothoid."""
    if sigma <= 0:
        return points
    r = int(3 * sigma)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    padded = np.concatenate([points[-r:], points, points[:r]])
    return np.stack([np.convolve(padded[:, c], k, mode="valid") for c in range(2)], axis=1)


def filleted_polygon(vertices: np.ndarray, radii: np.ndarray, ds: float = 0.5) -> np.ndarray:
    """Closed path along a counter-clockwise polygon whose corners are circular arcs.

    Raises ValueError if a fillet does not fit between its neighbours.
    """
    n = len(vertices)
    pts: list[np.ndarray] = []
    for i in range(n):
        p_prev, p, p_next = vertices[i - 1], vertices[i], vertices[(i + 1) % n]
        a = (p - p_prev) / np.linalg.norm(p - p_prev)
        b = (p_next - p) / np.linalg.norm(p_next - p)
        turn = math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b))
        r = float(radii[i])
        t = r * math.tan(abs(turn) / 2)
        start = p - a * t
        side = 1.0 if turn > 0 else -1.0
        normal = np.array([-a[1], a[0]]) * side
        centre = start + normal * r
        phi0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
        steps = max(2, int(abs(turn) * r / ds))
        phis = phi0 + np.linspace(0.0, turn, steps)
        arc = centre + r * np.stack([np.cos(phis), np.sin(phis)], axis=1)
        pts.append(arc)
    # the straights between consecutive arcs appear when the polyline is resampled
    return np.vstack(pts)


def _fillet_fits(vertices: np.ndarray, radii: np.ndarray, min_straight: float) -> bool:
    n = len(vertices)
    tangent_len = np.empty(n)
    for i in range(n):
        a = vertices[i] - vertices[i - 1]
        b = vertices[(i + 1) % n] - vertices[i]
        turn = math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b))
        tangent_len[i] = radii[i] * math.tan(abs(turn) / 2)
    edges = np.linalg.norm(np.roll(vertices, -1, axis=0) - vertices, axis=1)
    return bool(np.all(tangent_len + np.roll(tangent_len, -1) + min_straight <= edges))


def _turn_angles(vertices: np.ndarray) -> np.ndarray:
    a = vertices - np.roll(vertices, 1, axis=0)
    b = np.roll(vertices, -1, axis=0) - vertices
    return np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))


def _too_close(points: np.ndarray, clearance: float, min_arc: float, ds: float) -> bool:
    """True if two parts of the loop far apart along the track come closer than `clearance`."""
    step = max(1, int(2.5 / ds))
    p = points[::step]
    n = len(p)
    d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(-1))
    idx = np.arange(n)
    gap = np.abs(idx[:, None] - idx[None, :])
    gap = np.minimum(gap, n - gap) * step * ds
    return bool(np.any((d < clearance) & (gap > min_arc)))


def _try_generate(rng: np.random.Generator, spec: DifficultySpec) -> np.ndarray | None:
    n = int(rng.integers(spec.vertices[0], spec.vertices[1] + 1))
    # star-shaped polygon: sorted angles with jitter, radii varied so some corners are concave
    base = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ang = base + rng.uniform(-0.35, 0.35, n) * (2 * np.pi / n)
    rad = rng.uniform(0.55, 1.0, n)
    verts = np.stack([np.cos(ang) * rad, np.sin(ang) * rad], axis=1)
    target = rng.uniform(*spec.length_m)
    perim = np.linalg.norm(np.roll(verts, -1, axis=0) - verts, axis=1).sum()
    verts *= target / perim
    turns = np.abs(_turn_angles(verts))
    # the sharpest polygon corners become the hairpins; the gentlest the fast sweepers
    order = np.argsort(-turns)
    radii = np.empty(n)
    for rank, i in enumerate(order):
        if rank < spec.tight_corners:
            if turns[i] < math.radians(70):
                return None  # a "tight corner" that barely turns would be a kink, not a hairpin
            radii[i] = rng.uniform(*spec.tight_radius)
        else:
            lo = max(spec.min_radius, 30.0)
            hi = 60.0 if turns[i] > math.radians(75) else 220.0
            radii[i] = rng.uniform(lo, max(hi, lo + 10.0))
    # shrink non-tight fillets that do not fit their edges before giving up on the polygon
    for _ in range(6):
        if _fillet_fits(verts, radii, spec.min_straight_m):
            break
        loose = np.argsort(-turns)[spec.tight_corners:]
        radii[loose] = np.maximum(radii[loose] * 0.7, spec.min_radius)
    else:
        return None
    if not _fillet_fits(verts, radii, spec.min_straight_m):
        return None
    path = _resample_closed(filleted_polygon(verts, radii), ds=1.0)
    path = _smooth_closed(path, sigma=2.0)
    path = _resample_closed(path, ds=1.0)
    length = np.linalg.norm(np.roll(path, -1, axis=0) - path, axis=1).sum()
    if not spec.length_m[0] <= length <= spec.length_m[1]:
        return None
    if _too_close(path, clearance=ROAD_WIDTH_M + 12.0, min_arc=120.0, ds=1.0):
        return None
    return path


def _start_on_straight(path: np.ndarray) -> np.ndarray:
    """Rotate the sample order so s = 0 lies on the longest straight, 60 m before its end."""
    tmp = Track(path)
    straight = np.abs(tmp.curvature) < 1 / 400
    if straight.all() or not straight.any():
        return path
    best_len, best_end, run = 0, 0, 0
    for k in range(2 * tmp.n):
        i = k % tmp.n
        run = run + 1 if straight[i] else 0
        if run > best_len and run <= tmp.n:
            best_len, best_end = run, i
    start = (best_end - min(best_len // 2, int(60 / tmp.ds))) % tmp.n
    return np.roll(path, -start, axis=0)


@lru_cache(maxsize=64)
def generate_track(seed: int, difficulty: str = "normal") -> Track:
    """A procedurally generated closed-loop track; the same seed always gives the same track."""
    if difficulty not in SPECS:
        raise ValueError(f"difficulty must be one of {DIFFICULTIES}, got {difficulty!r}")
    spec = SPECS[difficulty]
    rng = np.random.default_rng([int(seed), DIFFICULTIES.index(difficulty)])
    for _ in range(2000):
        path = _try_generate(rng, spec)
        if path is not None:
            path = _start_on_straight(path)
            return Track(path, name=f"{difficulty}-{seed}", seed=int(seed), difficulty=difficulty)
    raise RuntimeError(f"could not generate a {difficulty} track for seed {seed}")


@lru_cache(maxsize=8)
def named_track(name: str) -> Track:
    """Fixed tracks: `circle` (R = 100 m), `oval` (two 180 m straights, R = 60 m), `classic`."""
    if name == "circle":
        phi = np.linspace(0, 2 * np.pi, int(2 * np.pi * 100), endpoint=False) - np.pi / 2
        return Track(np.stack([100 * np.cos(phi), 100 * np.sin(phi)], axis=1), name=name)
    if name == "oval":
        verts = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 120.0], [0.0, 120.0]])
        path = filleted_polygon(verts, np.full(4, 59.9))
        path = _resample_closed(path, ds=1.0)
        return Track(_start_on_straight(path), name=name)
    if name == "classic":
        verts = np.array([[0, 0], [520, 0], [560, 160], [380, 240], [300, 140],
                          [180, 300], [-60, 260], [-120, 80]], dtype=float)
        radii = np.array([40.0, 18.0, 30.0, 20.0, 45.0, 16.0, 60.0, 80.0])
        path = _smooth_closed(_resample_closed(filleted_polygon(verts, radii), ds=1.0), 2.0)
        return Track(_start_on_straight(_resample_closed(path, ds=1.0)), name=name)
    raise ValueError(f"unknown track name {name!r}; named tracks are {NAMED_TRACKS}")


def mirror_track(track: Track) -> Track:
    """`track` reflected left to right (x → −x) and driven the same way round: every left
    corner becomes a right one. The generator's loops all run counter-clockwise, so without
    mirrored tracks an agent never meets a right-hand corner."""
    return Track(track.points * np.array([-1.0, 1.0]), track.half_width,
                 name=MIRROR_PREFIX + track.name, seed=track.seed, difficulty=track.difficulty)


@lru_cache(maxsize=64)
def _mirrored(track: str, difficulty: str) -> Track:
    return mirror_track(get_track(track, difficulty))


def mirrored_base(track: int | str) -> str | None:
    """The seed or name that `track` mirrors (`"m1005"` → `"1005"`), or None where it is
    not a mirrored track."""
    if isinstance(track, str) and track.startswith(MIRROR_PREFIX):
        rest = track[len(MIRROR_PREFIX):]
        if rest.isdigit() or rest in NAMED_TRACKS:
            return rest
    return None


def get_track(track: int | str, difficulty: str = "normal") -> Track:
    """A track by seed (int, or a digit string) or by name; `m` before either (`"m1005"`,
    `"mclassic"`) gives its mirror image (see `mirror_track`)."""
    if (base := mirrored_base(track)) is not None:
        return _mirrored(base, difficulty)
    if isinstance(track, str) and not track.lstrip("-").isdigit():
        return named_track(track)
    return generate_track(int(track), difficulty)
