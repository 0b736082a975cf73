"""`SurfaceDetector`: whether the car is off the tarmac, from the ground's colour by the car.

In a chase view the ground right beside, behind and just ahead of the car is always in the
same place on screen. Tarmac there is a smooth low-saturation gray; grass is green, sand
beige, gravel speckled, and a wall the car is pressed against fills those patches with its
own colour and texture. Each patch (a rectangle of the frame, in fractions, from the game
profile) is described by seven numbers at a fixed working width — mean saturation, mean
and spread of brightness, Laplacian texture, and the shares of green, brown/beige and gray
pixels — and a logistic model fitted on frames labelled by eye (`fit_surface`, stored as an
npz beside the profile like the HUD glyphs) turns them into the probability that the car
is off the tarmac.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

Rect = tuple[float, float, float, float]
FEATURES = ("saturation", "value", "value_spread", "texture", "green", "brown", "gray")
_GREEN_HUE, _BROWN_HUE = (30, 90), (5, 30)  # OpenCV hue (0-180) bands of grass and sand
_GREEN_SAT, _BROWN_SAT, _GRAY_SAT = 0.2, 0.15, 0.1


def _rects(patches: Sequence[Sequence[float]]) -> tuple[Rect, ...]:
    out = tuple(tuple(float(v) for v in p) for p in patches)
    if not out:
        raise ValueError("surface: give at least one patch (x0, y0, x1, y1)")
    for p in out:
        if len(p) != 4 or not (0 <= p[0] < p[2] <= 1 and 0 <= p[1] < p[3] <= 1):
            raise ValueError(f"surface: a patch is (x0, y0, x1, y1) fractions of the frame "
                             f"with x0 < x1 and y0 < y1 in [0, 1], got {list(p)}")
    return out  # type: ignore[return-value]


def patch_features(frame: np.ndarray, patches: Sequence[Rect], work_width: int) -> np.ndarray:
    """The FEATURES of every patch of an HxWx3 RGB uint8 frame, concatenated."""
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"the surface detector needs HxWx3 RGB uint8 frames, got "
                         f"{frame.dtype} {frame.shape}")
    h0, w0 = frame.shape[:2]
    w, h = work_width, max(1, round(h0 * work_width / w0))
    im = cv2.resize(frame, (w, h), interpolation=cv2.INTER_AREA) if (w, h) != (w0, h0) else frame
    hsv = cv2.cvtColor(np.ascontiguousarray(im), cv2.COLOR_RGB2HSV).astype(np.float32)
    gray = cv2.cvtColor(np.ascontiguousarray(im), cv2.COLOR_RGB2GRAY).astype(np.float32)
    lap = np.abs(cv2.Laplacian(gray, cv2.CV_32F)) / 255.0
    out = []
    for x0, y0, x1, y1 in patches:
        r0, c0 = int(y0 * h), int(x0 * w)
        sl = (slice(r0, max(int(y1 * h), r0 + 1)), slice(c0, max(int(x1 * w), c0 + 1)))
        hue, sat, val = hsv[..., 0][sl], hsv[..., 1][sl] / 255.0, hsv[..., 2][sl] / 255.0
        out += [sat.mean(), val.mean(), val.std(), lap[sl].mean(),
                ((hue >= _GREEN_HUE[0]) & (hue <= _GREEN_HUE[1]) & (sat > _GREEN_SAT)).mean(),
                ((hue >= _BROWN_HUE[0]) & (hue < _BROWN_HUE[1]) & (sat > _BROWN_SAT)).mean(),
                (sat < _GRAY_SAT).mean()]
    return np.array(out, np.float64)


@dataclass(frozen=True)
class SurfaceModel:
    """A logistic model over standardised patch features: p(off) = σ(w·(f − mean)/scale + b)."""

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    bias: float

    def probability(self, features: np.ndarray) -> np.ndarray:
        z = (np.atleast_2d(features) - self.mean) / self.scale @ self.weights + self.bias
        return 1.0 / (1.0 + np.exp(-z))

    def save(self, path: str | Path) -> None:
        np.savez(path, mean=self.mean, scale=self.scale, weights=self.weights,
                 bias=np.array(self.bias))

    @staticmethod
    def load(path: str | Path) -> SurfaceModel:
        try:
            d = np.load(path)
            return SurfaceModel(d["mean"], d["scale"], d["weights"], float(d["bias"]))
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"surface model {path} cannot be read ({exc}); fit one with "
                             f"scripts/fit_surface.py") from None


def fit_surface(features: np.ndarray, labels: np.ndarray, l2: float = 0.05,
                steps: int = 3000, lr: float = 0.5) -> SurfaceModel:
    """Logistic regression (L2, gradient descent) of off-tarmac labels on patch features."""
    x = np.asarray(features, np.float64)
    y = np.asarray(labels, bool).astype(np.float64)
    if len(x) != len(y) or len(x) < 2 or y.min() == y.max():
        raise ValueError("fit_surface needs frames of both kinds (on and off the tarmac)")
    mean, scale = x.mean(0), x.std(0) + 1e-6
    z = (x - mean) / scale
    w, b = np.zeros(z.shape[1]), 0.0
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-(z @ w + b)))
        w -= lr * (z.T @ (p - y) / len(y) + l2 * w)
        b -= lr * float((p - y).mean())
    return SurfaceModel(mean, scale, w, b)


@dataclass
class SurfaceDetector:
    """Off the tarmac or not, per frame.

    Args:
        patches: (x0, y0, x1, y1) fractions of the frame: ground beside, behind and ahead of
            the car in the chase view.
        model: the fitted `SurfaceModel`, or the path of its npz (relative paths: to the
            shipped game profiles' folder, configs/games).
        work_width: frames are area-averaged to this width first (the model's features were
            measured at it).
        threshold: probability above which the frame counts as off the tarmac.
    """

    patches: Sequence[Sequence[float]]
    model: SurfaceModel | str | Path
    work_width: int = 96
    threshold: float = 0.5
    _rects: tuple[Rect, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._rects = _rects(self.patches)
        if self.work_width < 16:
            raise ValueError(f"surface: work_width must be at least 16, got {self.work_width}")
        if not 0 < self.threshold < 1:
            raise ValueError(f"surface: threshold must be in (0, 1), got {self.threshold}")
        if not isinstance(self.model, SurfaceModel):
            path = Path(self.model)
            if not path.is_absolute():
                from pixeldrive.games import games_dir

                path = games_dir() / path
            self.model = SurfaceModel.load(path)
        n = len(self._rects) * len(FEATURES)
        if self.model.weights.shape != (n,):
            raise ValueError(f"surface: the model has {self.model.weights.shape[0]} weights but "
                             f"{len(self._rects)} patches need {n}; refit it for these patches")

    def features(self, frame: np.ndarray) -> np.ndarray:
        return patch_features(frame, self._rects, self.work_width)

    def probability(self, frame: np.ndarray) -> float:
        """The probability that the car is off the tarmac in this RGB frame."""
        assert isinstance(self.model, SurfaceModel)
        return float(self.model.probability(self.features(frame))[0])

    def off_road(self, frame: np.ndarray) -> bool:
        return self.probability(frame) > self.threshold


def features_of(frames: np.ndarray, patches: Sequence[Sequence[float]], work_width: int
                ) -> np.ndarray:
    """The patch features of each frame of an (N, H, W, 3) stack."""
    rects = _rects(patches)
    return np.stack([patch_features(f, rects, int(work_width)) for f in frames])


def load_labelled(folder: str | Path) -> tuple[np.ndarray, list[dict]]:
    """Frames labelled on / off the tarmac: `frames.npz` (N, H, W, 3) and `labels.json`
    ({"frames": [{"track", "recording", "index", "hud_speed", "off_road"}, ...]}) in `folder`,
    as scripts/torcs_offroad_data.py packs them."""
    import json

    folder = Path(folder)
    try:
        frames = np.load(folder / "frames.npz")["frames"]
        rows = json.loads((folder / "labels.json").read_text())["frames"]
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"labelled frames in {folder} cannot be read: {exc}") from None
    if len(rows) != len(frames):
        raise ValueError(f"{folder}: {len(frames)} frames but {len(rows)} labels")
    return frames, rows
