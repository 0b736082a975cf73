"""The reward formulas, sim's and estimator's, against a table worked out by hand.

torcs: v·cos(angle) − |v·sin(angle)| − v·|track_pos|, v = speed / speed_unit (10 m/s);
progress: v·cos(angle).
"""

from __future__ import annotations

import math

import gymnasium as gym
import pytest

import pixeldrive  # noqa: F401  (registers Race-v0)
from pixeldrive.envs.race import torcs_reward
from pixeldrive.reward import RewardEstimator, progress_formula, torcs_formula
from pixeldrive.sim import GroundTruth, RaceSim

S3 = math.sqrt(3.0)

# (speed m/s, angle rad, track_pos, torcs reward, progress reward); v = speed / 10
CASES = [
    # straight down the middle at 20 m/s: v = 2, cos 1, sin 0 → 2
    (20.0, 0.0, 0.0, 2.0, 2.0),
    # 30° to the axis at v = 2, a quarter off centre: 2·(√3/2) − 2·½ − 2·¼ = √3 − 1.5
    (20.0, math.pi / 6, 0.25, S3 - 1.5, S3),
    # −30° (pointing right) is as bad as +30°, and track_pos −0.25 as +0.25
    (20.0, -math.pi / 6, -0.25, S3 - 1.5, S3),
    # 90° across the road at v = 1: 0 − 1 − 0 = −1, no progress
    (10.0, math.pi / 2, 0.0, -1.0, 0.0),
    # backwards at v = 0.5 on the edge: −0.5 − 0 − 0.5 = −1, progress −0.5
    (5.0, math.pi, 1.0, -1.0, -0.5),
    # 60° at v = 3, half way out: 3·½ − 3·(√3/2) − 3·½ = −1.5·√3
    (30.0, math.pi / 3, -0.5, -1.5 * S3, 1.5),
    # standing still earns nothing, wherever the car points
    (0.0, 1.0, 0.7, 0.0, 0.0),
]


def truth(speed: float, angle: float, track_pos: float) -> GroundTruth:
    return GroundTruth(speed=speed, angle=angle, track_pos=track_pos, progress=0.0, lap=0,
                       distance=0.0, off_track=False)


@pytest.mark.parametrize("speed, angle, track_pos, torcs, progress", CASES)
def test_sim_reward_table(speed, angle, track_pos, torcs, progress) -> None:
    assert torcs_reward(truth(speed, angle, track_pos), 10.0) == pytest.approx(torcs, abs=1e-9)
    # the speed unit scales the whole reward: at 5 m/s per unit, twice the value
    assert torcs_reward(truth(speed, angle, track_pos), 5.0) == pytest.approx(2 * torcs,
                                                                              abs=1e-9)


@pytest.mark.parametrize("speed, angle, track_pos, torcs, progress", CASES)
def test_estimator_formula_table(speed, angle, track_pos, torcs, progress) -> None:
    v = speed / 10.0
    assert torcs_formula(v, angle, track_pos) == pytest.approx(torcs, abs=1e-9)
    assert progress_formula(v, angle, track_pos) == pytest.approx(progress, abs=1e-9)


def test_estimator_passes_speed_in_units_to_the_formula(oval, chase_cam) -> None:
    # a formula that records its arguments: the estimator hands it speed / speed_unit
    seen = []
    est = RewardEstimator(reward=lambda v, a, p: seen.append((v, a, p)) or 0.0,
                          speed_unit=4.0)
    sim = RaceSim(oval.track)
    sim.reset(s=10.0, lateral=1.0, heading_offset=0.05, speed=12.0)
    for _ in range(4):
        sim.step(0.0, 0.4, 0.0)
        e = est.update(chase_cam.render(sim.car.x, sim.car.y, sim.car.heading))
    assert e.speed > 5.0
    assert seen[-1] == (pytest.approx(e.speed / 4.0), pytest.approx(e.angle),
                        pytest.approx(e.track_pos))


def test_race_env_steps_pay_the_torcs_reward_of_their_ground_truth() -> None:
    env = gym.make("pixeldrive/Race-v0", track_seed="oval", obs_type="state",
                   max_steps=200)
    env.reset(seed=3)
    seen_turning = False
    for t in range(40):
        steer = 0.6 if t % 10 < 5 else -0.6
        _, reward, terminated, truncated, info = env.step([steer, 1.0, 0.0])
        if terminated or truncated:
            break
        v, angle, pos = info["speed"] / 10.0, info["angle"], info["track_pos"]
        # written out here, not with the library's function
        expected = v * math.cos(angle) - abs(v * math.sin(angle)) - v * abs(pos)
        assert reward == pytest.approx(expected, rel=1e-6, abs=1e-9), t
        seen_turning |= abs(v * math.sin(angle)) > 0.01
    assert seen_turning, "the car never drove at an angle: the sin term went untested"
    env.close()
