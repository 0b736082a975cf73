"""The car: a kinematic bicycle model with an engine, brakes, drag and a grip limit.

The bicycle model gives the yaw rate from speed and steering angle; the tyres can only supply
`mu * g` of lateral acceleration, so a car that enters a corner too fast runs wide
(understeer) and scrubs speed instead of following the line — which is what makes braking
before tight corners necessary. Off the road the grip is lower and the rolling drag higher.
Plain Python floats: a step costs a few microseconds, far less than numpy calls would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

G = 9.81


@dataclass(frozen=True)
class CarParams:
    mass: float = 1000.0  # kg
    wheelbase: float = 2.6  # m
    cg_to_rear: float = 1.3  # m, rear axle to centre of gravity
    max_steer: float = 0.40  # rad at the front wheels, at standstill
    # the steering range narrows with speed, as in most driving games (full lock at 15 m/s is
    # half the standstill angle), so one step of full steer at speed is not an instant spin
    steer_speed_ref: float = 15.0  # m/s
    engine_power: float = 150_000.0  # W
    max_drive_force: float = 8_000.0  # N, traction limit at low speed
    max_brake_force: float = 11_000.0  # N
    drag: float = 1.5  # N per (m/s)^2; with the power above, top speed ~46 m/s
    rolling: float = 150.0  # N
    grip: float = 1.0  # tyre friction coefficient on the road
    offroad_grip: float = 0.55
    offroad_rolling: float = 2_500.0  # N: grass slows the car hard
    slide_scrub: float = 0.35  # share of the unmet lateral force that scrubs speed

    def steer_limit(self, speed: float) -> float:
        """Front-wheel angle (rad) that steer = ±1 gives at `speed` m/s."""
        return self.max_steer / (1.0 + speed / self.steer_speed_ref)

    @property
    def top_speed(self) -> float:
        """Speed where engine power equals drag plus rolling resistance (m/s)."""
        v = 40.0
        for _ in range(50):  # Newton on P/v = drag v^2 + rolling
            f = self.engine_power / v - self.drag * v * v - self.rolling
            df = -self.engine_power / v**2 - 2 * self.drag * v
            v -= f / df
        return v


@dataclass
class CarState:
    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0  # rad, world frame, 0 = +x
    speed: float = 0.0  # m/s along the car's velocity, never negative
    yaw_rate: float = 0.0  # rad/s
    slip: float = 0.0  # rad, velocity direction relative to heading (body side-slip)
    steer: float = 0.0  # rad, applied front-wheel angle
    sliding: bool = False  # lateral demand exceeded the grip this step

    @property
    def speed_x(self) -> float:
        return self.speed * math.cos(self.slip)

    @property
    def speed_y(self) -> float:
        return self.speed * math.sin(self.slip)


def step_car(
    car: CarState, steer: float, accel: float, brake: float, dt: float, on_road: bool,
    p: CarParams,
) -> None:
    """Advance `car` in place by `dt` seconds under normalised controls."""
    v = car.speed
    # steer -1 is full left; a positive wheel angle turns counter-clockwise (left) in the
    # world frame, hence the sign
    delta = -steer * p.steer_limit(v)
    grip = p.grip if on_road else p.offroad_grip

    # longitudinal forces: power-limited engine, brakes, drag and rolling resistance
    drive = accel * min(p.max_drive_force, p.engine_power / max(v, 1.0))
    resist = p.drag * v * v + (p.rolling if on_road else p.offroad_rolling)
    if v <= 0.0:
        resist = 0.0
    force = drive - brake * p.max_brake_force - resist

    # kinematic bicycle: side-slip at the centre of gravity and the resulting yaw rate
    tan_d = math.tan(delta)
    beta = math.atan(p.cg_to_rear / p.wheelbase * tan_d)
    yaw_rate = v * math.cos(beta) * tan_d / p.wheelbase
    lat_demand = abs(v * yaw_rate)
    lat_limit = grip * G
    car.sliding = lat_demand > lat_limit
    if car.sliding:
        # the tyres saturate: the car turns only as fast as the grip allows, and the
        # unmet lateral force scrubs speed
        scale = lat_limit / lat_demand
        yaw_rate *= scale
        beta *= scale
        force -= p.slide_scrub * p.mass * (lat_demand - lat_limit)

    v_new = v + force / p.mass * dt
    if v_new < 0.0:
        v_new = 0.0
    v_avg = 0.5 * (v + v_new)
    heading = car.heading + yaw_rate * dt
    mid = car.heading + 0.5 * yaw_rate * dt + beta
    car.x += v_avg * math.cos(mid) * dt
    car.y += v_avg * math.sin(mid) * dt
    car.heading = math.remainder(heading, math.tau)
    car.speed = v_new
    car.yaw_rate = yaw_rate
    car.slip = beta
    car.steer = delta
