"""`RewardEstimator`: a TORCS-style reward and episode ends from frames alone.

Each frame goes through `PixelChangeSpeed` (speed and yaw from the motion of the ground) and
`LaneDetector` (offset and heading from the painted lines). The lane fit is taken when it is
confident; between confident frames, offset and heading are carried forward by dead
reckoning with the measured motion, so a frame without visible lines neither invents a place
on the road nor forgets the last one. Heading is kept as a continuous angle: a lane fit only
gives it modulo π (a road looks the same both ways), so each fit is read on the branch
nearest the integrated yaw, which is what makes a car that turned round show up as reversed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .formula import FORMULAS, RewardFormula
from .geometry import SIM_CHASE, GroundCamera, PinholeCamera, PointsCamera, ViewMask, prepare
from .lanes import LaneDetector, LaneEstimate, LaneSettings, RoadModel
from .speed import CONTROL_DT, PixelChangeSpeed, SpeedCalibration, SpeedEstimate
from .speedometer import SpeedometerReader
from .surface import SurfaceDetector

# fit by `python scripts/fit_speed_calibration.py --seeds 0-99 --steps 60` (chase camera,
# 128 px): the flow is metric by construction, so its fit is close to the identity
SIM_SPEED_CALIBRATION = SpeedCalibration(flow_scale=1.0005, flow_bias=0.0286,
                                         change_scale=49.838, change_bias=0.0)

@dataclass(frozen=True)
class Estimate:
    """What one frame says. `speed` m/s (calibrated), `track_pos` +1 left edge / −1 right
    edge, `angle` rad (car minus road heading, positive = pointing left, tracked through
    ±90° and wrapped to (−π, π]), `confidence` of this frame's lane fit in [0, 1], `reward`
    by the configured formula, and the episode-end flags."""

    speed: float
    track_pos: float
    angle: float
    confidence: float
    reward: float
    off_road: bool  # off the road for `offroad_frames` frames in a row
    stuck: bool  # quiet for `stuck_frames` frames in a row
    reversed: bool  # heading within π − reverse_angle of backwards
    terminated: bool  # any of the flags the estimator was told to end episodes on
    yaw: float  # rad turned since the last frame, positive = left
    lane_seen: bool  # this frame's lane fit was confident, consistent, and used
    quiet_frames: int  # consecutive frames under the stuck speed
    speed_from: str  # "flow", "change" (frame differencing) or "speedometer"


def _tuples(value):
    """Lists (as YAML gives them) as tuples, all the way down."""
    if isinstance(value, (list, tuple)):
        return tuple(_tuples(v) for v in value)
    return value


def _plain(cls, value):
    """A settings object from itself, None, or a mapping of its fields (a game profile)."""
    if isinstance(value, dict):
        return cls(**{k: _tuples(v) for k, v in value.items()})
    return value


def _camera(value):
    """A camera from a model, a sim CameraSpec, a sim preset name ("chase", "driver"), or a
    mapping: pinhole fields (height, offset, pitch_deg, hfov_deg) or image_points and
    ground_points."""
    if isinstance(value, str):
        from ..sim import CameraSpec

        return CameraSpec.preset(value)
    if isinstance(value, dict):
        if "image_points" in value or "ground_points" in value:
            return _plain(PointsCamera, value)
        return _plain(PinholeCamera, value)
    return value


class RewardEstimator:
    """Pixel-only reward and termination for driving games.

    Defaults fit the built-in sim's chase camera at any frame size; a game profile passes
    its own camera geometry, masks, road model and thresholds — as objects, or as the plain
    mappings and lists a YAML profile holds (`camera: {height: 3.0}`, `mask: {rects:
    [[0.7, 0.85, 1.0, 1.0]], car_box: null}`, `speedometer: {region: [...]}`).

    Args:
        camera: a `PinholeCamera`, a `PointsCamera`, a sim `CameraSpec` or preset name.
        mask: HUD rectangles and the car body fixed in the view (`ViewMask`).
        road: road width and painted lines (`RoadModel`).
        dt: seconds between frames.
        speed_calibration: to m/s (None: the plain geometric estimate).
        work_width: frames wider than this are scaled down to it (aspect kept) first.
        reward: "torcs", "progress", or a callable (speed / speed_unit, angle, track_pos).
        speed_unit: m/s that count as speed 1 in the reward.
        offroad_penalty, stuck_penalty: the reward (negated) of a frame that is off the road
            (or stuck) by the terminal rules below, as the sim's env gives for ending there.
        min_confidence: lane fits below this are not used (the state is carried forward).
        offroad_margin: off the road means |track_pos| > 1 + this.
        offroad_frames, stuck_frames, stuck_speed, reverse_angle: terminal detection.
        terminate_on: which of "off_road", "stuck", "reversed" set `terminated`.
        lane_settings: search knobs of the lane detector.
        gate_angle, gate_offset, gate_frames, gate_age: a confident fit further than this
            (rad, half widths; widening with the frames since the last fit) from the state
            carried by the measured motion is taken only after `gate_frames` such fits in a
            row; after `gate_age` frames without a fit, any confident fit is taken.
        speedometer: a HUD speed read-out to take the speed from whenever it reads: a
            `SpeedometerReader` (its region is masked out of the ground) or anything with
            `read(frame) -> m/s | None`, such as a profile's glyph reader (`HudSpeed`).
        surface: a `SurfaceDetector` (or its arguments): off the road is then what it says
            of each RGB frame instead of |track_pos| > 1.
    """

    def __init__(
        self,
        camera: GroundCamera | object = SIM_CHASE,
        mask: ViewMask | None = None,
        road: RoadModel | None = None,
        dt: float = CONTROL_DT,
        speed_calibration: SpeedCalibration | None = SIM_SPEED_CALIBRATION,
        work_width: int = 128,
        reward: str | RewardFormula = "torcs",
        speed_unit: float = 10.0,
        offroad_penalty: float = 20.0,
        stuck_penalty: float = 20.0,
        min_confidence: float = 0.5,
        offroad_margin: float = 0.0,
        offroad_frames: int = 1,
        stuck_frames: int = 50,
        stuck_speed: float = 1.0,
        reverse_angle: float = 0.75 * math.pi,
        terminate_on: tuple[str, ...] = ("off_road", "stuck"),
        lane_settings: LaneSettings | None = None,
        gate_angle: float = 0.1,
        gate_offset: float = 0.2,
        gate_frames: int = 3,
        gate_age: int = 10,
        speedometer: SpeedometerReader | Any | None = None,
        surface: SurfaceDetector | None = None,
    ) -> None:
        camera, mask, road = _camera(camera), _plain(ViewMask, mask), _plain(RoadModel, road)
        speed_calibration = _plain(SpeedCalibration, speed_calibration)
        speedometer = _plain(SpeedometerReader, speedometer)
        surface = _plain(SurfaceDetector, surface)
        lane_settings = _plain(LaneSettings, lane_settings)
        if not hasattr(camera, "image_to_ground"):
            # a sim CameraSpec: its driver's-eye view shows no car body
            if mask is None and getattr(camera, "kind", "chase") == "driver":
                mask = ViewMask(car_box=None)
            camera = PinholeCamera.from_spec(camera)
        if isinstance(reward, str):
            if reward not in FORMULAS:
                raise ValueError(f"reward must be one of {tuple(FORMULAS)} or a callable, got "
                                 f"{reward!r}")
            reward = FORMULAS[reward]
        for name, value in (("offroad_frames", offroad_frames), ("stuck_frames", stuck_frames),
                            ("work_width", work_width)):
            if int(value) < 1:
                raise ValueError(f"{name} must be at least 1, got {value}")
        if isinstance(terminate_on, str):
            terminate_on = (terminate_on,)
        bad = set(terminate_on) - {"off_road", "stuck", "reversed"}
        if bad:
            raise ValueError(f"terminate_on may name 'off_road', 'stuck', 'reversed'; got "
                             f"{sorted(bad)}")
        if speed_unit <= 0:
            raise ValueError(f"speed_unit must be positive, got {speed_unit}")
        self.camera = camera
        self.mask = mask or ViewMask()
        self.speedometer = speedometer
        self.surface = surface
        if getattr(speedometer, "region", None) is not None:
            self.mask = dataclasses.replace(self.mask,
                                            rects=self.mask.rects + (speedometer.region,))
        self.road = road or RoadModel()
        self.work_width = int(work_width)
        self.formula: RewardFormula = reward
        self.speed_unit, self.offroad_penalty = speed_unit, offroad_penalty
        self.stuck_penalty = stuck_penalty
        self.min_confidence, self.offroad_margin = min_confidence, offroad_margin
        self.offroad_frames, self.stuck_frames = int(offroad_frames), int(stuck_frames)
        self.stuck_speed, self.reverse_angle = stuck_speed, reverse_angle
        self.terminate_on = tuple(terminate_on)
        self.gate_angle, self.gate_offset = gate_angle, gate_offset
        self.gate_frames, self.gate_age = int(gate_frames), int(gate_age)
        self.speed = PixelChangeSpeed(camera, self.mask, dt, speed_calibration,
                                      work_width=self.work_width)
        self.lanes = LaneDetector(camera, self.road, self.mask, settings=lane_settings,
                                  work_width=self.work_width)
        self.reset()

    def reset(self) -> None:
        """Forget the episode: motion history, carried lane state and all counters."""
        self.speed.reset()
        self._track_pos = 0.0
        self._angle = 0.0
        self._seen = False  # a confident lane fit since the reset
        self._age = 0  # frames since the last fit was taken
        self._rejected = 0  # confident fits in a row that disagreed with the carried state
        self._curvature = 0.0
        self._off_count = 0
        self._quiet = 0
        self.last_lane: LaneEstimate = LaneEstimate.none()
        self.last_speed: SpeedEstimate | None = None

    def update(self, frame: np.ndarray) -> Estimate:
        """Take the next frame (HxW gray or HxWx3 RGB uint8, any size) and estimate."""
        gray = prepare(frame, self.work_width)
        sp = self.speed.update(gray)
        lane = self.lanes.detect(gray)
        self.last_speed, self.last_lane = sp, lane
        speed, source = sp.speed, "flow" if sp.from_flow else "change"
        if self.speedometer is not None:
            # the read-out is sharper on the full frame than on the working-size one
            shown = self.speedometer.read(frame)
            if shown is not None:
                speed, source = shown, "speedometer"
        self._dead_reckon(sp.yaw, sp.motion if sp.from_flow else None)
        seen = lane.confidence >= self.min_confidence and self._accept(lane)
        if seen:
            self._curvature = lane.curvature
            self._track_pos = lane.track_pos
            self._angle = self._branch(lane.angle)
            self._seen, self._age, self._rejected = True, 0, 0
        else:
            self._age += 1
        self._angle = math.remainder(self._angle, math.tau)

        if self.surface is not None:
            # the ground's colour by the car says it directly, where the game has a model
            off_now = self.surface.off_road(frame)
        else:
            off_now = abs(self._track_pos) > 1.0 + self.offroad_margin
        self._off_count = self._off_count + 1 if off_now else 0
        self._quiet = self._quiet + 1 if speed < self.stuck_speed else 0
        off_road = self._off_count >= self.offroad_frames
        stuck = self._quiet >= self.stuck_frames
        rev = abs(self._angle) > self.reverse_angle
        flags = {"off_road": off_road, "stuck": stuck, "reversed": rev}
        terminated = any(flags[name] for name in self.terminate_on)
        if off_road:
            reward = -self.offroad_penalty
        elif stuck:
            reward = -self.stuck_penalty
        else:
            reward = float(self.formula(speed / self.speed_unit, self._angle,
                                        self._track_pos))
        return Estimate(speed=float(speed), track_pos=float(self._track_pos),
                        angle=float(self._angle), confidence=float(lane.confidence),
                        reward=reward, off_road=off_road, stuck=stuck, reversed=rev,
                        terminated=terminated, yaw=float(sp.yaw), lane_seen=seen,
                        quiet_frames=self._quiet, speed_from=source)

    def _branch(self, angle: float) -> float:
        """A fit knows the heading modulo π (a road looks the same both ways): read it on
        the branch nearest the carried heading."""
        if not self._seen:
            return angle
        return angle + round((self._angle - angle) / math.pi) * math.pi

    def _accept(self, lane: LaneEstimate) -> bool:
        """Whether a confident fit agrees with the carried state closely enough to be taken.

        A fit that jumps away from where the measured motion says the car is, is taken only
        once it has persisted for `gate_frames` frames: one frame fooled by a curb or a
        shadow does not move the estimate, and a real change still gets through.
        """
        if not self._seen or self._age > self.gate_age:
            return True
        slack = 1.0 + 0.5 * self._age
        d_angle = abs(math.remainder(self._branch(lane.angle) - self._angle, math.tau))
        d_pos = abs(lane.track_pos - self._track_pos)
        if d_angle <= self.gate_angle * slack and d_pos <= self.gate_offset * slack:
            return True
        self._rejected += 1
        return self._rejected >= self.gate_frames

    def _dead_reckon(self, yaw: float, disp: tuple[float, float] | None) -> None:
        """Carry offset and heading through the last frame's motion: the car turned by `yaw`
        and moved by `disp` (previous car frame); the road turned by its last curvature."""
        if disp is None:
            self._angle += yaw
            return
        a = self._angle
        # across the road: the car's displacement projected on the road's left normal
        lateral = float(disp[0]) * math.sin(a) + float(disp[1]) * math.cos(a)
        along = float(disp[0]) * math.cos(a) - float(disp[1]) * math.sin(a)
        self._track_pos += lateral / self.road.half_width
        self._angle = a + yaw - self._curvature * along
