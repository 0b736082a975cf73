"""A scripted expert driver that uses the sim's ground truth.

Pure pursuit on the centre line for steering, and a speed profile from the track's curvature
(the grip-limited corner speed, then backwards for braking distance and forwards for
acceleration) for the pedals. It proves a track is drivable, gives reference lap times and
feeds datasets and tests. It reads the sim directly, so it only drives the built-in sim.
"""

from __future__ import annotations

import math

import numpy as np

from .car import CarParams, G
from .track import Track
from .world import RaceSim


def speed_profile(track: Track, params: CarParams, grip_margin: float = 0.8,
                  brake_decel: float = 7.0, window_m: float = 6.0) -> np.ndarray:
    """Target speed (m/s) at every centre-line sample."""
    n = track.n
    k = max(1, int(window_m / track.ds))
    # the car cuts corners a little and feels the curvature around it, not at a point
    curv = np.abs(track.curvature)
    curv = np.max(np.stack([np.roll(curv, j) for j in range(-k, k + 1)]), axis=0)
    v = np.sqrt(grip_margin * params.grip * G / np.maximum(curv, 1e-6))
    v = np.minimum(v, params.top_speed)
    ds = track.ds
    for _ in range(2):  # twice round, so the constraint wraps over the start line
        for i in range(n - 1, -1, -1):  # braking: reachable from the next sample's speed
            j = (i + 1) % n
            v[i] = min(v[i], math.sqrt(v[j] ** 2 + 2 * brake_decel * ds))
    return v


class Expert:
    """Drives a `RaceSim`; `act(sim)` returns (steer, accel, brake)."""

    def __init__(self, track: Track, params: CarParams | None = None, lookahead_time: float = 0.5,
                 min_lookahead: float = 7.0, max_lookahead: float = 30.0,
                 speed_scale: float = 1.0) -> None:
        self.track = track
        self.params = params or CarParams()
        self.profile = speed_profile(track, self.params) * speed_scale
        self.lookahead_time = lookahead_time
        self.min_lookahead = min_lookahead
        self.max_lookahead = max_lookahead

    def target_speed(self, s: float, speed: float) -> float:
        # look a short time ahead so braking starts before the profile drops
        i = int((s + 0.3 * speed) / self.track.ds) % self.track.n
        return float(self.profile[i])

    def act(self, sim: RaceSim) -> tuple[float, float, float]:
        car, p = sim.car, self.params
        look = min(max(self.lookahead_time * car.speed, self.min_lookahead), self.max_lookahead)
        tx, ty = self.track.point_at(sim.s + look)
        dx, dy = tx - car.x, ty - car.y
        alpha = math.atan2(dy, dx) - car.heading
        alpha = math.remainder(alpha, math.tau)
        dist = math.hypot(dx, dy)
        delta = math.atan2(2.0 * p.wheelbase * math.sin(alpha), dist)
        # delta > 0 turns left, which is negative steer
        steer = max(-1.0, min(1.0, -delta / p.steer_limit(car.speed)))

        v_target = self.target_speed(sim.s, car.speed)
        err = v_target - car.speed
        accel = max(0.0, min(1.0, 0.5 * err + 0.3)) if err > 0 else 0.0
        brake = max(0.0, min(1.0, -0.35 * err)) if err < -0.5 else 0.0
        return steer, accel, brake


def expert_lap(track: Track, params: CarParams | None = None, max_time: float = 400.0,
               physics_dt: float = 0.02, substeps: int = 5) -> dict:
    """Drive one lap with the expert: lap time, speeds, and whether it stayed on the road."""
    sim = RaceSim(track, params, physics_dt=physics_dt, substeps=substeps)
    expert = Expert(track, sim.params)
    speeds, max_off = [], 0.0
    while sim.time < max_time and sim.laps < 1:
        sim.step(*expert.act(sim))
        speeds.append(sim.car.speed)
        max_off = max(max_off, abs(sim.track_pos))
    return {
        "completed": sim.laps >= 1 and max_off <= 1.0,
        "lap_time": sim.lap_times[0] if sim.lap_times else None,
        "mean_speed": float(np.mean(speeds)) if speeds else 0.0,
        "max_speed": float(np.max(speeds)) if speeds else 0.0,
        "max_abs_track_pos": max_off,
        "steps": len(speeds),
    }
