"""Record TORCS frames with the HUD's speed, for fitting and scoring the pixel reward.

Launches TORCS headless from its profile (`GameLauncher`) on a track and drives it through
`pixeldrive/Screen-v0` at the profile's control rate. `--driver human` drives the human car
with scripted patterns that leave the road now and then (full throttle, swerves held for a
while, hard stops); `--driver inferno` (or any robot module with `--robot-idx`) puts a TORCS
robot in the car instead, which covers the whole speed range along the racing line. Every
`--restart-every` steps the race restarts from the grid (speed 0 again). Saves an npz with
the frames (scaled to `--size`, RGB), the HUD speed (km/h, -1 where unread), the lap and the
action of each step.

    flock /tmp/torcs.lock python scripts/record_torcs_drive.py --track g-track-1 \\
        --driver human --steps 1200 --out /tmp/torcs-g1-human.npz
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pixeldrive.games import load_profile  # noqa: E402
from pixeldrive.launch import GameLauncher  # noqa: E402
from pixeldrive.launch.torcs_race import robot_in_car  # noqa: E402


class ScriptedDriver:
    """Throttle with a wandering steer, swerves held for 5-25 steps that take the car onto
    the verge or into a wall, and hard stops: a drive that is on and off the tarmac."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.noise = 0.0
        self.hold, self.left = np.zeros(3, np.float32), 0

    def __call__(self) -> np.ndarray:
        rng = self.rng
        self.noise = float(np.clip(0.85 * self.noise + rng.normal(0, 0.08), -0.4, 0.4))
        if self.left <= 0:
            kind = rng.choice(["straight", "swerve", "stop", "coast"], p=[0.5, 0.3, 0.1, 0.1])
            self.left = int(rng.integers(5, 25))
            if kind == "straight":
                self.hold = np.array([0.0, 1.0, 0.0], np.float32)
            elif kind == "swerve":
                side = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.0))
                self.hold = np.array([side, float(rng.uniform(0.3, 1.0)), 0.0], np.float32)
            elif kind == "stop":
                self.hold = np.array([0.0, 0.0, 1.0], np.float32)
            else:
                self.hold = np.array([0.0, 0.0, 0.0], np.float32)
        self.left -= 1
        action = self.hold.copy()
        action[0] = float(np.clip(action[0] + self.noise, -1, 1))
        return action


def record(track: str, driver: str, robot_idx: int, steps: int, restart_every: int,
           size: tuple[int, int], seed: int, view: str = "torcs-chase") -> dict[str, np.ndarray]:
    from pixeldrive.envs.screen import ScreenEnv

    profile = load_profile(view)  # the view the pixel reward is fitted for
    human = driver == "human"
    if not human:
        profile = robot_in_car(profile, driver, robot_idx)
    rng = np.random.default_rng(seed)
    frames, speeds, laps, actions, episode = [], [], [], [], []
    with GameLauncher(profile, track=track) as game:
        env = ScreenEnv(profile, display=game.display, actuator=None if human else "null",
                        max_steps=restart_every, render_mode="rgb_array")
        try:
            ep = 0
            while len(frames) < steps:
                _, info = env.reset()
                drive = ScriptedDriver(rng)
                done = False
                while not done and len(frames) < steps:
                    action = drive() if human else np.zeros(3, np.float32)
                    _, _, term, trunc, info = env.step(action)
                    done = term or trunc
                    frame = env.render()
                    frames.append(cv2.resize(frame, size, interpolation=cv2.INTER_AREA))
                    hud = info.get("hud") or {}
                    speeds.append(-1 if hud.get("speed") is None else hud["speed"])
                    laps.append(-1 if hud.get("lap") is None else hud["lap"])
                    actions.append(action)
                    episode.append(ep)
                ep += 1
        finally:
            env.close()
    return {"frames": np.stack(frames), "hud_speed": np.array(speeds, np.float32),
            "lap": np.array(laps, np.int16), "action": np.stack(actions),
            "episode": np.array(episode, np.int16), "track": np.array(track),
            "driver": np.array(driver), "game": np.array(view)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--track", default="g-track-1")
    ap.add_argument("--game", default="torcs-chase",
                    help="the TORCS profile, whose camera the frames show (torcs: the bumper)")
    ap.add_argument("--driver", default="human", help="human, or a robot module (inferno)")
    ap.add_argument("--robot-idx", type=int, default=9, help="the robot's car7-trb1 slot")
    ap.add_argument("--steps", type=int, default=1200)
    ap.add_argument("--restart-every", type=int, default=400)
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    t0 = time.time()
    data = record(args.track, args.driver, args.robot_idx, args.steps, args.restart_every,
                  (w, h), args.seed, args.game)
    np.savez_compressed(args.out, **data)
    s = data["hud_speed"]
    print(f"{len(s)} frames in {time.time() - t0:.0f} s -> {args.out}; HUD speed read on "
          f"{(s >= 0).mean():.0%}, max {s.max():.0f} km/h")


if __name__ == "__main__":
    main()
