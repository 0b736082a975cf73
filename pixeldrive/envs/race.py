"""`pixeldrive/Race-v0`: the built-in sim as a gymnasium env.

Observation: the last `stack` gray frames of `size`×`size` pixels, oldest first,
`Box(0, 255, (stack, size, size), uint8)`; or with `obs_type="state"` a TORCS-like vector.
Action: `Box([-1, 0, 0], [1, 1, 1], float32)` = (steer, accel, brake), steer −1 = full left.
`info` carries the ground truth the pixel reward estimator is scored against.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pixeldrive.actuation import ACTION_HIGH, ACTION_LOW

from .. import RACE_MAX_STEPS
from ..reward.formula import torcs_formula
from ..sim import CAMERAS, DIFFICULTIES, Camera, CameraSpec, GroundTruth, RaceSim, get_scene
from ..sim.world import RANGE_ANGLES_DEG, RANGE_MAX
from .stack import FrameStacker

REWARDS = ("torcs", "progress")
STATE_FIELDS = ("angle", "track_pos", "speed_x", "speed_y", "yaw_rate") + tuple(
    f"range_{a}" for a in RANGE_ANGLES_DEG)

STATE_BOUND = 10.0  # state features are scaled to about [-1, 1]; clipped to this bound

RewardFn = Callable[[GroundTruth, float], float]


def torcs_reward(truth: GroundTruth, speed_unit: float) -> float:
    """`torcs_formula` on the sim's ground truth, speed in `speed_unit`s."""
    return torcs_formula(truth.speed / speed_unit, truth.angle, truth.track_pos)


def validate_action(action: Any) -> tuple[float, float, float]:
    """Clip a (steer, accel, brake) action into range; NaN or inf is an error, not a clip."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"action must have shape (3,) = (steer, accel, brake), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action contains NaN or inf: {a.tolist()}")
    return (min(1.0, max(-1.0, float(a[0]))), min(1.0, max(0.0, float(a[1]))),
            min(1.0, max(0.0, float(a[2]))))


class RaceEnv(gym.Env):
    """One car on a procedurally generated (or named) track, seen through an offscreen camera.

    Args:
        track_seed: a track seed (int), a named track ("circle", "oval", "classic"), or a
            sequence of seeds to draw from at every reset (training on many tracks).
        difficulty: "easy", "normal" or "hard" generator settings.
        obs_type: "pixels" (stacked gray frames) or "state" (TORCS-like vector).
        size: frame width and height in pixels; stack: frames per observation.
        camera: "chase", "driver" or "topdown".
        physics_dt, action_repeat: physics step (s) and physics steps per env step.
        laps: laps to complete before the episode terminates.
        max_steps: env steps before truncation.
        reward: "torcs", "progress" (metres gained along the centre line per speed_unit), or a
            callable (truth, speed_unit) -> float.
        speed_unit: m/s that count as speed 1 in the reward.
        offroad_penalty: reward of the step that ends the episode off the road (negated).
        stuck_penalty: reward of the step that ends the episode stuck (negated); without it,
            standing still (reward 0) would beat any risk of leaving the road.
        offroad_grace: env steps the car may stay off the road before the episode ends.
        stuck_speed, stuck_steps: the episode ends after `stuck_steps` steps under `stuck_speed`.
        start: "grid" (s = 0, centred) or "random" (anywhere along the track, small offsets).
        start_speed: m/s the car has at reset (a rolling start; 0 = standing).
        grid_share: with start "random", the share of resets that start on the grid instead,
            from rest: evaluation's standing start at the chequered line, seen in training.
        render_mode: None or "rgb_array"; render_size: (width, height) of that colour view.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        track_seed: int | str | Sequence[int | str] = 0,
        difficulty: str = "normal",
        obs_type: str = "pixels",
        size: int = 128,
        stack: int = 4,
        camera: str = "chase",
        physics_dt: float = 0.02,
        action_repeat: int = 5,
        laps: int = 1,
        max_steps: int = RACE_MAX_STEPS,
        reward: str | RewardFn = "torcs",
        speed_unit: float = 10.0,
        offroad_penalty: float = 20.0,
        stuck_penalty: float = 20.0,
        offroad_grace: int = 0,
        stuck_speed: float = 1.0,
        stuck_steps: int = 50,
        start: str = "grid",
        start_speed: float = 0.0,
        grid_share: float = 0.0,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 360),
    ) -> None:
        self._check_args(difficulty, obs_type, size, stack, camera, physics_dt, action_repeat,
                         laps, max_steps, reward, speed_unit, offroad_grace, stuck_steps, start,
                         render_mode, render_size)
        if isinstance(track_seed, (int, np.integer, str)):
            self.track_pool: list[int | str] = [track_seed if isinstance(track_seed, str)
                                                else int(track_seed)]
        else:
            self.track_pool = [t if isinstance(t, str) else int(t) for t in track_seed]
            if not self.track_pool:
                raise ValueError("track_seed: the sequence of track seeds is empty")
        self.difficulty, self.obs_type, self.size, self.stack = difficulty, obs_type, size, stack
        self.camera_kind, self.render_mode, self.render_size = camera, render_mode, render_size
        self.laps, self.max_steps, self.speed_unit = laps, max_steps, speed_unit
        self.offroad_penalty, self.offroad_grace = offroad_penalty, offroad_grace
        self.stuck_penalty = stuck_penalty
        self.stuck_speed, self.stuck_steps, self.start = stuck_speed, stuck_steps, start
        if not 0.0 <= start_speed <= 60.0:
            raise ValueError(f"RaceEnv argument start_speed={start_speed!r}: must be in "
                             "[0, 60] m/s")
        self.start_speed = float(start_speed)
        if not 0.0 <= grid_share <= 1.0:
            raise ValueError(f"RaceEnv argument grid_share={grid_share!r}: must be in [0, 1]")
        self.grid_share = float(grid_share)
        self.physics_dt, self.action_repeat = physics_dt, action_repeat
        self._reward_fn: RewardFn = (
            reward if callable(reward) else torcs_reward if reward == "torcs" else self._progress)
        self.metadata = {**self.metadata, "render_fps": round(1 / (physics_dt * action_repeat))}

        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        if obs_type == "pixels":
            self.observation_space = spaces.Box(0, 255, (stack, size, size), np.uint8)
            self._camera = Camera(CameraSpec.preset(camera), size, size, channels=1)
            self._stacker = FrameStacker(stack, size, size)
            self._frame = np.empty((size, size), np.uint8)
        else:
            self.observation_space = spaces.Box(-STATE_BOUND, STATE_BOUND, (len(STATE_FIELDS),),
                                                np.float32)
        self._rgb_camera: Camera | None = None
        self._scene = None
        self.sim: RaceSim | None = None

    @staticmethod
    def _check_args(difficulty, obs_type, size, stack, camera, physics_dt, action_repeat, laps,
                    max_steps, reward, speed_unit, offroad_grace, stuck_steps, start,
                    render_mode, render_size) -> None:
        def bad(name: str, value: Any, why: str) -> ValueError:
            return ValueError(f"RaceEnv argument {name}={value!r}: {why}")

        if difficulty not in DIFFICULTIES:
            raise bad("difficulty", difficulty, f"must be one of {DIFFICULTIES}")
        if obs_type not in ("pixels", "state"):
            raise bad("obs_type", obs_type, "must be 'pixels' or 'state'")
        if not isinstance(size, (int, np.integer)) or size < 16:
            raise bad("size", size, "must be an integer of at least 16 pixels")
        if not isinstance(stack, (int, np.integer)) or stack < 1:
            raise bad("stack", stack, "must be an integer of at least 1")
        if camera not in CAMERAS:
            raise bad("camera", camera, f"must be one of {CAMERAS}")
        if not physics_dt > 0:
            raise bad("physics_dt", physics_dt, "must be positive")
        for name, value in (("action_repeat", action_repeat), ("laps", laps),
                            ("max_steps", max_steps), ("stuck_steps", stuck_steps)):
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise bad(name, value, "must be an integer of at least 1")
        if not callable(reward) and reward not in REWARDS:
            raise bad("reward", reward, f"must be one of {REWARDS} or a callable")
        if not speed_unit > 0:
            raise bad("speed_unit", speed_unit, "must be positive")
        if offroad_grace < 0:
            raise bad("offroad_grace", offroad_grace, "must be 0 or more")
        if start not in ("grid", "random"):
            raise bad("start", start, "must be 'grid' or 'random'")
        if render_mode not in (None, "rgb_array"):
            raise bad("render_mode", render_mode, "must be None or 'rgb_array'")
        if len(render_size) != 2 or min(render_size) < 16:
            raise bad("render_size", render_size, "must be (width, height), each at least 16")

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        track = options.get("track_seed")
        if track is None:
            track = self.track_pool[int(self.np_random.integers(len(self.track_pool)))]
        scene = get_scene(track, self.difficulty, colour=self.render_mode == "rgb_array")
        if scene is not self._scene:
            self._scene = scene
            if self.obs_type == "pixels":
                self._camera.set_texture(scene.texture, scene.gray_pyramid)
            if self._rgb_camera is not None:
                self._rgb_camera.set_texture(scene.texture, scene.rgb_pyramid)
        tr = scene.track
        if self.sim is None or self.sim.track is not tr:
            self.sim = RaceSim(tr, physics_dt=self.physics_dt, substeps=self.action_repeat)
        if self.start == "grid":
            self.sim.reset(speed=self.start_speed)
        # the extra draw only when asked for, so runs without a grid share replay as before
        elif self.grid_share > 0 and float(self.np_random.uniform()) < self.grid_share:
            self.sim.reset(speed=0.0)  # evaluation's standing start
        else:
            s = float(self.np_random.uniform(0, tr.length))
            lateral = float(self.np_random.uniform(-0.3, 0.3)) * tr.half_width
            self.sim.reset(s=s, lateral=lateral,
                           heading_offset=float(self.np_random.uniform(-0.1, 0.1)),
                           speed=self.start_speed)
        self._steps = 0
        self._offroad_steps = 0
        self._slow_steps = 0
        self._last_distance = 0.0
        self._track_id = track
        if self.obs_type == "pixels":
            car = self.sim.car
            obs = self._stacker.reset(self._camera.render(car.x, car.y, car.heading))
        else:
            obs = self._state()
        return obs, self._info(self.sim.truth(), None)

    def step(self, action):
        if self.sim is None:
            raise RuntimeError("RaceEnv.step called before reset")
        steer, accel, brake = validate_action(action)
        sim = self.sim
        sim.step(steer, accel, brake)
        self._steps += 1
        truth = sim.truth()

        self._offroad_steps = self._offroad_steps + 1 if truth.off_track else 0
        self._slow_steps = self._slow_steps + 1 if truth.speed < self.stuck_speed else 0
        reason = None
        if self._offroad_steps > self.offroad_grace:
            reason = "off_track"
        elif self._slow_steps >= self.stuck_steps:
            reason = "stuck"
        elif truth.lap >= self.laps:
            reason = "laps"
        reward = float(self._reward_fn(truth, self.speed_unit))
        if reason == "off_track":
            reward = -self.offroad_penalty
        elif reason == "stuck":
            reward = -self.stuck_penalty
        self._last_distance = truth.distance
        terminated = reason is not None
        truncated = not terminated and self._steps >= self.max_steps
        if truncated:
            reason = "time_limit"

        if self.obs_type == "pixels":
            car = sim.car
            obs = self._stacker.push(self._camera.render(car.x, car.y, car.heading,
                                                         out=self._frame))
        else:
            obs = self._state()
        return obs, reward, terminated, truncated, self._info(truth, reason)

    def render(self):
        if self.render_mode != "rgb_array" or self.sim is None:
            return None
        if self._rgb_camera is None:
            w, h = self.render_size
            self._rgb_camera = Camera(CameraSpec.preset(self.camera_kind), w, h, channels=3)
            self._rgb_camera.set_texture(self._scene.texture, self._scene.rgb_pyramid)
        car = self.sim.car
        return self._rgb_camera.render(car.x, car.y, car.heading)

    # -- helpers ------------------------------------------------------------------------------
    def _progress(self, truth: GroundTruth, speed_unit: float) -> float:
        return (truth.distance - self._last_distance) / (speed_unit * self.sim.dt)

    def _state(self) -> np.ndarray:
        sim, car = self.sim, self.sim.car
        ranges = sim.range_finders(self._scene.texture.road_mask, self._scene.world_to_tex)
        head = np.array([sim.angle / math.pi, sim.track_pos, car.speed_x / 50.0,
                         car.speed_y / 50.0, car.yaw_rate / 2.0], np.float32)
        state = np.concatenate([head, np.where(ranges < 0, -1.0, ranges / RANGE_MAX)])
        return np.clip(state, -STATE_BOUND, STATE_BOUND).astype(np.float32)

    def _info(self, truth: GroundTruth, reason: str | None) -> dict[str, Any]:
        return {
            "speed": truth.speed, "angle": truth.angle, "track_pos": truth.track_pos,
            "progress": truth.progress, "lap": truth.lap, "off_track": truth.off_track,
            "distance": truth.distance, "laps_done": truth.distance / self.sim.track.length,
            "lap_times": truth.lap_times, "time": self.sim.time, "track_seed": self._track_id,
            "steps": self._steps, "termination": reason,
        }

    @property
    def track(self):
        return None if self._scene is None else self._scene.track
