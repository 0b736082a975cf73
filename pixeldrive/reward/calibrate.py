"""Frames with ground truth from the sim, and the speed calibration fitted on them.

`drive` runs the sim's expert with noise — a wandering steer, drifts that take the car off
the road, hard stops that leave it standing — and renders every step through any number of
cameras, so estimators can be fitted and scored against the truth on the same trajectory.

    python scripts/fit_speed_calibration.py [--seeds 0-99] [--steps 150]

prints the `SpeedCalibration` to store in `estimator.SIM_SPEED_CALIBRATION`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from ..sim import Camera, CameraSpec, Expert, RaceSim, get_scene
from .speed import SpeedCalibration, fit_linear


@dataclass(frozen=True)
class Truth:
    episode: int
    speed: float
    angle: float
    track_pos: float
    off_track: bool


class NoisyDriver:
    """The expert with a correlated steering wander, off-road drifts and hard stops."""

    def __init__(self, sim: RaceSim, rng: np.random.Generator, drift_rate: float = 0.012,
                 stop_rate: float = 0.01) -> None:
        self.sim, self.rng = sim, rng
        self.expert = Expert(sim.track, sim.params, speed_scale=float(rng.uniform(0.55, 1.0)))
        self.drift_rate, self.stop_rate = drift_rate, stop_rate
        self.noise = 0.0
        self.drift, self.drift_left = 0.0, 0
        self.stop_left = 0

    def act(self) -> tuple[float, float, float]:
        steer, accel, brake = self.expert.act(self.sim)
        rng = self.rng
        self.noise = 0.8 * self.noise + float(rng.normal(0.0, 0.1))
        if self.drift_left == 0 and rng.random() < self.drift_rate:
            self.drift_left = int(rng.integers(8, 30))
            self.drift = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.15, 0.6))
        if self.stop_left == 0 and rng.random() < self.stop_rate:
            self.stop_left = int(rng.integers(5, 60))
        if self.drift_left:
            # the driver lets go of the line: a fixed steer the expert does not correct
            self.drift_left -= 1
            steer = self.drift
        if self.stop_left:
            self.stop_left -= 1
            accel, brake = 0.0, 1.0
        return float(np.clip(steer + self.noise, -1, 1)), accel, brake


def drive(seeds: Sequence[int], cameras: dict[str, CameraSpec], steps: int,
          rng: np.random.Generator, difficulty: str = "normal", size: int = 128,
          offroad_grace: int = 25, max_offset: float = 2.5,
          ) -> Iterator[tuple[dict[str, np.ndarray], Truth, bool]]:
    """Yield (frames by camera name, truth, new_episode) for every step on every track.

    An episode starts at rest somewhere on the track and ends when the car has been off the
    road for `offroad_grace` steps or is `max_offset` half widths from the centre.
    """
    episode = -1
    for seed in seeds:
        scene = get_scene(int(seed), difficulty)
        cams = {}
        for name, spec in cameras.items():
            cam = Camera(spec, size, size, 1)
            cam.set_texture(scene.texture, scene.gray_pyramid)
            cams[name] = cam
        sim = RaceSim(scene.track)
        new = True
        off = 0
        driver = None
        for _ in range(steps):
            if new:
                episode += 1
                sim.reset(s=float(rng.uniform(0, scene.track.length)),
                          lateral=float(rng.uniform(-0.3, 0.3)) * scene.track.half_width,
                          heading_offset=float(rng.uniform(-0.1, 0.1)))
                driver = NoisyDriver(sim, rng)
                off = 0
            else:
                sim.step(*driver.act())
            t = sim.truth()
            car = sim.car
            frames = {name: cam.render(car.x, car.y, car.heading) for name, cam in cams.items()}
            yield frames, Truth(episode, t.speed, t.angle, t.track_pos, t.off_track), new
            off = off + 1 if t.off_track else 0
            new = off > offroad_grace or abs(t.track_pos) > max_offset


def jitter(frame: np.ndarray, rng: np.random.Generator, gain: tuple[float, float] = (0.6, 1.4),
           bias: tuple[float, float] = (-40.0, 40.0)) -> np.ndarray:
    """A frame with random contrast (gain) and brightness (bias), clipped to uint8."""
    g, b = float(rng.uniform(*gain)), float(rng.uniform(*bias))
    return np.clip(frame.astype(np.float32) * g + b, 0, 255).astype(np.uint8)


def fit_calibration(seeds: Sequence[int], steps: int, seed: int = 0,
                    estimator_factory: Callable | None = None) -> SpeedCalibration:
    """Fit m/s = scale·v + bias (v the geometric flow speed) on the frames with flow, and
    the frame-difference fallback (m/s = scale·change) on all frames."""
    from .estimator import RewardEstimator

    rng = np.random.default_rng(seed)
    make = estimator_factory or (lambda: RewardEstimator(speed_calibration=None))
    est = make()
    rows = []
    for frames, truth, new in drive(seeds, {"chase": CameraSpec.preset("chase")}, steps, rng):
        if new:
            est.reset()
        est.update(frames["chase"])
        sp = est.last_speed
        if not new:
            # uncalibrated, `speed` is the geometric speed the coefficients apply to
            rows.append((sp.speed, sp.change, sp.from_flow, truth.speed))
    r = np.array(rows, np.float64)
    flow = r[:, 2] > 0
    fs, fb = fit_linear(r[flow, 0], r[flow, 3])
    # the fallback stands in for failed flow: fit it on every frame, where the truth is
    # known, and through the origin, so that a picture that does not change reads as still
    cs, cb = fit_linear(r[:, 1], r[:, 3], through_origin=True)
    return SpeedCalibration(round(fs, 4), round(fb, 4), round(cs, 3), round(cb, 3))


def seed_range(text: str) -> list[int]:
    """"0-99" or "3,5,8" → seeds."""
    out: list[int] = []
    for part in text.split(","):
        if "-" in part.strip()[1:]:
            lo, hi = part.split("-", 1)
            out.extend(range(int(lo), int(hi) + 1))
        else:
            out.append(int(part))
    return out
