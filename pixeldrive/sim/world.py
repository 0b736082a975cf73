"""`RaceSim`: one car on one track, stepped at the control rate, with its ground truth.

No gymnasium here: the env layer decides rewards, terminations and observations; this class
only moves the car and measures where it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .car import CarParams, CarState, step_car
from .track import Track

# TORCS's default track-sensor angles, degrees relative to the car's heading
RANGE_ANGLES_DEG = (-90, -75, -60, -45, -30, -20, -15, -10, -5, 0,
                    5, 10, 15, 20, 30, 45, 60, 75, 90)
RANGE_MAX = 200.0


@dataclass
class GroundTruth:
    speed: float  # m/s
    angle: float  # rad, car heading minus track heading, positive = pointing left of the axis
    track_pos: float  # lateral offset / half width: +1 left edge, -1 right edge
    progress: float  # fraction of the current lap, [0, 1)
    lap: int  # laps completed
    distance: float  # m along the centre line since the start (negative when reversing)
    off_track: bool
    lap_times: list[float] = field(default_factory=list)


class RaceSim:
    """A car on a track, advanced by `substeps` physics steps of `physics_dt` per control step."""

    def __init__(self, track: Track, params: CarParams | None = None, physics_dt: float = 0.02,
                 substeps: int = 5) -> None:
        if physics_dt <= 0:
            raise ValueError(f"physics_dt must be positive, got {physics_dt}")
        if substeps < 1:
            raise ValueError(f"substeps must be at least 1, got {substeps}")
        self.track = track
        self.params = params or CarParams()
        self.physics_dt = physics_dt
        self.substeps = substeps
        self.car = CarState()
        self.reset()

    @property
    def dt(self) -> float:
        """Seconds of simulated time per control step."""
        return self.physics_dt * self.substeps

    def reset(self, s: float = 0.0, lateral: float = 0.0, heading_offset: float = 0.0,
              speed: float = 0.0) -> None:
        tr = self.track
        x, y = tr.point_at(s)
        i = int((s % tr.length) / tr.ds) % tr.n
        nx, ny = float(tr.normals[i, 0]), float(tr.normals[i, 1])
        self.car = CarState(x=x + nx * lateral, y=y + ny * lateral,
                            heading=float(tr.headings[i]) + heading_offset, speed=float(speed))
        self.time = 0.0
        self.lap_start_time = 0.0
        self.lap_times: list[float] = []
        self._index, self.s, self.lateral = tr.project(self.car.x, self.car.y)
        self.start_s = self.s
        self.distance = 0.0

    def step(self, steer: float, accel: float, brake: float) -> None:
        """One control step. Controls are already validated: steer [-1,1], pedals [0,1]."""
        on_road = abs(self.lateral) <= self.track.half_width
        car, p, dt = self.car, self.params, self.physics_dt
        for _ in range(self.substeps):
            step_car(car, steer, accel, brake, dt, on_road, p)
        self.time += self.dt
        old_s = self.s
        self._index, self.s, self.lateral = self.track.project(car.x, car.y, self._index)
        delta = self.s - old_s
        half = self.track.length / 2
        if delta > half:
            delta -= self.track.length
        elif delta < -half:
            delta += self.track.length
        laps_before = self.laps
        self.distance += delta
        if self.laps > laps_before:
            self.lap_times.append(self.time - self.lap_start_time)
            self.lap_start_time = self.time

    @property
    def laps(self) -> int:
        return max(0, int(math.floor(self.distance / self.track.length)))

    @property
    def angle(self) -> float:
        return math.remainder(self.car.heading - float(self.track.headings[self._index]),
                              math.tau)

    @property
    def track_pos(self) -> float:
        return self.lateral / self.track.half_width

    def truth(self) -> GroundTruth:
        laps_f = self.distance / self.track.length
        return GroundTruth(
            speed=self.car.speed, angle=self.angle, track_pos=self.track_pos,
            progress=laps_f - math.floor(laps_f), lap=self.laps, distance=self.distance,
            off_track=bool(abs(self.lateral) > self.track.half_width), lap_times=list(self.lap_times),
        )

    def range_finders(self, road_mask: np.ndarray, world_to_tex: np.ndarray,
                      angles_deg: tuple[float, ...] = RANGE_ANGLES_DEG, step: float = 1.0,
                      max_range: float = RANGE_MAX) -> np.ndarray:
        """Distance (m) to the road edge along rays from the car, by marching the road mask.

        Like TORCS's track sensors, every ray reads -1 while the car is off the road.
        """
        if abs(self.lateral) > self.track.half_width:
            return np.full(len(angles_deg), -1.0, np.float32)
        ang = self.car.heading + np.radians(np.asarray(angles_deg, np.float64))
        d = np.arange(step, max_range + step / 2, step)
        wx = self.car.x + np.cos(ang)[:, None] * d[None, :]
        wy = self.car.y + np.sin(ang)[:, None] * d[None, :]
        m = world_to_tex
        col = np.clip((m[0, 0] * wx + m[0, 2]).astype(np.int64), 0, road_mask.shape[1] - 1)
        row = np.clip((m[1, 1] * wy + m[1, 2]).astype(np.int64), 0, road_mask.shape[0] - 1)
        off = road_mask[row, col] == 0
        first = np.where(off.any(axis=1), off.argmax(axis=1), len(d))
        return (first * step).astype(np.float32).clip(0, max_range)
