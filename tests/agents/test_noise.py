"""Action noise: OU and Gaussian noise have the statistics they claim; brake pulses hold the brake."""

import json

import numpy as np
import pytest

from pixeldrive.agents.exploration import EpsilonSchedule
from pixeldrive.agents.noise import (
    BrakePulses,
    GaussianNoise,
    NoisyContinuousExploration,
    OrnsteinUhlenbeckNoise,
)


def ar1_stationary_std(theta, sigma, dt):
    a = 1.0 - theta * dt
    return sigma * np.sqrt(dt / (1.0 - a * a))


def test_ou_noise_has_the_stationary_mean_and_std_of_its_ar1_process():
    theta = np.array([0.15, 0.6, 1.0])
    mu = np.array([0.0, 0.5, -0.1])
    sigma = np.array([0.3, 0.1, 0.05])
    noise = OrnsteinUhlenbeckNoise(theta, mu, sigma, dt=1.0, rng=6)
    samples = np.array([noise.sample() for _ in range(100_000)])[1000:]
    np.testing.assert_allclose(samples.mean(axis=0), mu, atol=0.02)
    expected_std = ar1_stationary_std(theta, sigma, 1.0)
    np.testing.assert_allclose(samples.std(axis=0), expected_std, rtol=0.03)
    np.testing.assert_allclose(noise.stationary_std(), expected_std)
    # Correlation one step apart is 1 - theta dt: the noise is temporally correlated.
    lag1 = [np.corrcoef(samples[:-1, d], samples[1:, d])[0, 1] for d in range(3)]
    np.testing.assert_allclose(lag1, 1.0 - theta, atol=0.02)


def test_ou_noise_with_small_dt_matches_the_exact_std():
    theta, sigma, dt = np.array([0.5, 2.0, 5.0]), np.array([0.3, 0.1, 0.2]), 0.1
    noise = OrnsteinUhlenbeckNoise(theta, 0.0, sigma, dt=dt, rng=16)
    samples = np.array([noise.sample() for _ in range(60_000)])[2000:]
    np.testing.assert_allclose(samples.std(axis=0), ar1_stationary_std(theta, sigma, dt), rtol=0.05)


def test_ou_small_theta_std_approaches_sigma_over_sqrt_two_theta():
    noise = OrnsteinUhlenbeckNoise(theta=0.01, mu=0.0, sigma=0.2, dt=0.1, size=1)
    assert noise.stationary_std()[0] == pytest.approx(0.2 / np.sqrt(2 * 0.01), rel=1e-3)


def test_ou_without_noise_reverts_to_mu_geometrically():
    theta = np.array([0.1, 0.5, 0.9])
    mu = np.array([0.0, 0.5, -0.1])
    noise = OrnsteinUhlenbeckNoise(theta, mu, sigma=0.0, dt=0.5, x0=[2.0, -1.0, 3.0])
    x0 = np.array([2.0, -1.0, 3.0])
    for k in range(1, 30):
        expected = mu + (x0 - mu) * (1.0 - theta * 0.5) ** k
        np.testing.assert_allclose(noise.sample(), expected, rtol=1e-6, atol=1e-7)
    noise.reset()
    np.testing.assert_array_equal(noise.x, x0)


def test_ou_scalars_broadcast_and_sizes_are_checked():
    noise = OrnsteinUhlenbeckNoise(theta=0.15, mu=0.0, sigma=0.2, size=3, rng=7)
    assert noise.sample().shape == (3,) and noise.sample().dtype == np.float32
    np.testing.assert_array_equal(noise.theta, [0.15, 0.15, 0.15])
    with pytest.raises(ValueError):
        OrnsteinUhlenbeckNoise(theta=[0.1, 0.2], mu=0.0, sigma=0.2, size=3)
    with pytest.raises(ValueError):
        OrnsteinUhlenbeckNoise(theta=2.5, mu=0.0, sigma=0.2, dt=1.0)


def test_ou_state_dict_round_trip_continues_the_same_path():
    args = ([0.6, 1.0, 1.0], [0.0, 0.5, -0.1], [0.3, 0.1, 0.05])
    original = OrnsteinUhlenbeckNoise(*args, rng=8)
    for _ in range(25):
        original.sample()
    resumed = OrnsteinUhlenbeckNoise(*args, rng=9)
    resumed.load_state_dict(json.loads(json.dumps(original.state_dict())))
    for _ in range(25):
        np.testing.assert_array_equal(original.sample(), resumed.sample())


def test_gaussian_noise_per_dimension_sigma():
    noise = GaussianNoise([0.3, 0.1, 0.0], rng=10)
    samples = np.array([noise.sample() for _ in range(40_000)])
    np.testing.assert_allclose(samples.mean(axis=0), 0.0, atol=0.01)
    np.testing.assert_allclose(samples.std(axis=0), [0.3, 0.1, 0.0], rtol=0.03, atol=1e-12)
    resumed = GaussianNoise([0.3, 0.1, 0.0], rng=11)
    resumed.load_state_dict(json.loads(json.dumps(noise.state_dict())))
    np.testing.assert_array_equal(noise.sample(), resumed.sample())


LOW, HIGH = [-1.0, 0.0, 0.0], [1.0, 1.0, 1.0]


def test_continuous_exploration_clips_to_the_bounds():
    explorer = NoisyContinuousExploration(GaussianNoise(5.0, rng=12), None, LOW, HIGH)
    actions = np.array([explorer.select([0.9, 0.05, 0.95]) for _ in range(2000)])
    assert actions.dtype == np.float32
    assert np.all(actions >= LOW) and np.all(actions <= HIGH)
    # Noise this large reaches both bounds on every dimension.
    assert np.all(actions.min(axis=0) == LOW) and np.all(actions.max(axis=0) == HIGH)


def test_continuous_exploration_scales_noise_by_epsilon():
    policy_action = np.array([0.1, 0.4, 0.2])
    schedule = EpsilonSchedule(epsilon=0.5, method="linear", epsilon_decay=0.25, min_epsilon=0.0)
    explorer = NoisyContinuousExploration(GaussianNoise(0.1, rng=13), schedule, LOW, HIGH)
    reference = GaussianNoise(0.1, rng=13)
    for epsilon in (0.5, 0.25, 0.0):
        assert explorer.epsilon == epsilon
        expected = np.clip(policy_action + epsilon * reference.sample(), LOW, HIGH)
        np.testing.assert_allclose(explorer.select(policy_action), expected, rtol=1e-6)
        schedule.step()
    assert explorer.epsilon == 0.0
    np.testing.assert_allclose(explorer.select(policy_action), policy_action, rtol=1e-6)


def test_continuous_exploration_reset_and_resume():
    def make(seed):
        noise = OrnsteinUhlenbeckNoise(
            [0.6, 1.0, 1.0], [0.0, 0.5, -0.1], [0.3, 0.1, 0.05], rng=seed
        )
        return NoisyContinuousExploration(noise, EpsilonSchedule(epsilon=1.0), LOW, HIGH)

    original = make(14)
    for _ in range(10):
        original.select([0.0, 0.5, 0.0])
    resumed = make(15)
    resumed.load_state_dict(json.loads(json.dumps(original.state_dict())))
    for _ in range(10):
        np.testing.assert_array_equal(
            original.select([0.0, 0.5, 0.0]), resumed.select([0.0, 0.5, 0.0])
        )
    original.reset()
    np.testing.assert_array_equal(original.noise.x, [0.0, 0.5, -0.1])


def pulse_runs(braking: np.ndarray) -> list[int]:
    """The lengths of the runs of True in a boolean sequence."""
    runs, n = [], 0
    for b in braking:
        if b:
            n += 1
        elif n:
            runs.append(n)
            n = 0
    return runs + ([n] if n else [])


def test_brake_pulses_hold_a_uniform_brake_with_the_throttle_released():
    pulses = BrakePulses(rate=0.05, max_steps=8, rng=21)
    policy = np.array([0.3, 0.9, 0.0])
    out = np.array([pulses.apply(policy, epsilon=1.0) for _ in range(40_000)])
    braking = out[:, 2] > 0
    np.testing.assert_array_equal(out[~braking], np.tile(policy, (int((~braking).sum()), 1)))
    assert np.all(out[braking, 1] == 0.0) and np.all(out[:, 0] == 0.3)  # steer untouched
    runs = pulse_runs(braking)
    # a pulse starts at rate 0.05 per free step and lasts 1..8 steps, 4.5 on average
    # (back-to-back pulses merge into one run, so runs are a little fewer and longer)
    assert 1.0 <= min(runs) and max(runs) <= 16
    assert abs(np.mean(braking) - 0.05 * 4.5 / (1 + 0.05 * 4.5)) < 0.02
    # one strength per pulse, uniform over [0, 1]
    starts = np.flatnonzero(braking & ~np.r_[False, braking[:-1]])
    strengths = out[starts, 2]
    assert abs(strengths.mean() - 0.5) < 0.05 and strengths.min() < 0.05 < 0.95 < strengths.max()
    assert policy[2] == 0.0  # the caller's action is not written to


def test_brake_pulses_scale_with_epsilon_and_end_with_the_episode():
    def braking_share(epsilon: float) -> float:
        pulses = BrakePulses(rate=0.05, max_steps=8, rng=22)
        return float(np.mean([pulses.apply(np.zeros(3), epsilon)[2] > 0 for _ in range(20_000)]))

    assert braking_share(0.0) == 0.0
    for epsilon in (0.25, 1.0):  # starts at rate × ε, pulses 4.5 steps long either way
        started = 0.05 * epsilon * 4.5
        assert abs(braking_share(epsilon) - started / (1 + started)) < 0.015
    pulses = BrakePulses(rate=1.0, max_steps=1000, rng=23)
    assert pulses.apply(np.zeros(3), 1.0)[2] > 0 or pulses.strength == 0.0
    assert pulses.left > 0
    pulses.reset()
    assert pulses.left == 0


def test_brake_pulses_resume_mid_pulse_and_refuse_bad_settings():
    explorer = NoisyContinuousExploration(GaussianNoise(0.1, rng=24), EpsilonSchedule(1.0), LOW,
                                          HIGH, BrakePulses(0.2, 10, rng=25))
    for _ in range(7):
        explorer.select([0.0, 0.8, 0.0])
    state = json.loads(json.dumps(explorer.state_dict()))
    resumed = NoisyContinuousExploration(GaussianNoise(0.1, rng=0), EpsilonSchedule(1.0), LOW,
                                         HIGH, BrakePulses(0.2, 10, rng=0))
    resumed.load_state_dict(state)
    for _ in range(200):
        np.testing.assert_array_equal(explorer.select([0.0, 0.8, 0.0]),
                                      resumed.select([0.0, 0.8, 0.0]))
    with pytest.raises(ValueError, match="rate"):
        BrakePulses(0.0, 5)
    with pytest.raises(ValueError, match="max_steps"):
        BrakePulses(0.1, 0)
