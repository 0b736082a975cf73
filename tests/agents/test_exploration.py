"""Exploration: schedules hit their documented values; epsilon-greedy explores as configured."""

import json

import gymnasium as gym
import numpy as np
import pytest

from pixeldrive.agents.exploration import EpsilonGreedy, EpsilonSchedule
from pixeldrive.envs.wrappers import DiscretizeControls, brake_weights


def test_linear_schedule_holds_until_decay_start_then_reaches_min_exactly_and_stays():
    schedule = EpsilonSchedule(
        epsilon=1.0, method="linear", epsilon_decay=0.1, epsilon_decay_start=10, min_epsilon=0.05
    )
    assert [schedule.value_at(t) for t in range(11)] == [1.0] * 11
    assert schedule.value_at(11) == pytest.approx(0.9)
    assert schedule.value_at(19) == pytest.approx(0.1)
    # 0.95 / 0.1 = 9.5 decays: the floor comes at the 10th, episode 20.
    assert schedule.value_at(19) > 0.05
    assert all(schedule.value_at(t) == 0.05 for t in range(20, 1000))


def test_linear_schedule_floor_despite_float_rounding():
    # 1.0 - 99 * 0.01 is 0.010000000000000009 in floats.
    schedule = EpsilonSchedule(epsilon=1.0, method="linear", epsilon_decay=0.01, min_epsilon=0.01)
    assert schedule.value_at(98) == pytest.approx(0.02)
    assert schedule.value_at(99) == 0.01
    assert schedule.value_at(100) == 0.01


def test_exponential_schedule_is_epsilon_times_decay_to_the_k_floored():
    schedule = EpsilonSchedule(
        epsilon=0.8,
        method="exponential",
        epsilon_decay=0.9,
        epsilon_decay_start=5,
        min_epsilon=0.01,
    )
    assert all(schedule.value_at(t) == 0.8 for t in range(6))
    for k in range(1, 200):
        assert schedule.value_at(5 + k) == pytest.approx(max(0.8 * 0.9**k, 0.01), rel=1e-12)
    # 0.8 * 0.9**41 = 0.0106, 0.8 * 0.9**42 = 0.0096.
    assert schedule.value_at(5 + 41) > 0.01
    assert schedule.value_at(5 + 42) == 0.01


def test_none_schedule_is_constant():
    schedule = EpsilonSchedule(epsilon=0.3, method="none", epsilon_decay=0.5)
    assert {schedule.value_at(t) for t in range(100)} == {0.3}


def test_step_and_observe_follow_the_unit():
    per_episode = EpsilonSchedule(epsilon=1.0, epsilon_decay=0.25, min_epsilon=0.0)
    assert per_episode.unit == "episode"
    assert per_episode.observe(episode_ended=False) == 1.0
    assert per_episode.observe(episode_ended=False) == 1.0
    assert per_episode.observe(episode_ended=True) == 0.75
    assert per_episode.t == 1

    per_step = EpsilonSchedule(epsilon=1.0, epsilon_decay=0.25, epsilon_decay_per_step=True)
    assert per_step.unit == "step"
    assert [per_step.observe(episode_ended=False) for _ in range(5)] == [0.75, 0.5, 0.25, 0.0, 0.0]

    schedule = EpsilonSchedule(epsilon=1.0, epsilon_decay=0.1, epsilon_decay_start=2)
    values = [schedule.step() for _ in range(6)]
    assert values == [schedule.value_at(t) for t in range(1, 7)]
    assert values[:2] == [1.0, 1.0]


def test_from_strategy_reads_the_training_language_fields():
    strategy = {
        "epsilon": 0.9,
        "method": "exponential",
        "epsilon_decay": 0.5,
        "epsilon_decay_start": 3,
        "min_epsilon": 0.1,
        "epsilon_decay_per_step": True,
        "theta": [0.6, 1.0, 1.0],
    }
    schedule = EpsilonSchedule.from_strategy(strategy)
    assert schedule.method == "exponential" and schedule.unit == "step"
    assert schedule.value_at(3) == 0.9
    assert schedule.value_at(4) == pytest.approx(0.45)
    assert schedule.value_at(100) == 0.1


@pytest.mark.parametrize(
    "kwargs",
    [
        {"method": "cosine"},
        {"epsilon": 0.1, "min_epsilon": 0.2},
        {"method": "exponential", "epsilon_decay": 1.5},
        {"method": "exponential", "epsilon_decay": 0.0},
        {"method": "linear", "epsilon_decay": -0.1},
        {"epsilon_decay_start": -1},
    ],
)
def test_schedule_rejects_bad_fields(kwargs):
    with pytest.raises(ValueError):
        EpsilonSchedule(**kwargs)


def test_schedule_state_dict_round_trip():
    schedule = EpsilonSchedule(epsilon=1.0, epsilon_decay=0.01, epsilon_decay_per_step=True)
    for _ in range(37):
        schedule.step()
    resumed = EpsilonSchedule(epsilon=1.0, epsilon_decay=0.01, epsilon_decay_per_step=True)
    resumed.load_state_dict(json.loads(json.dumps(schedule.state_dict())))
    assert resumed.value == schedule.value == pytest.approx(0.63)


def test_epsilon_greedy_extremes_and_rate():
    n = 5
    greedy = EpsilonGreedy(n, EpsilonSchedule(epsilon=0.0, method="none"), rng=0)
    assert all(greedy.select(3) == 3 for _ in range(1000))

    uniform = EpsilonGreedy(n, EpsilonSchedule(epsilon=1.0, method="none"), rng=1)
    counts = np.bincount([uniform.select(3) for _ in range(10_000)], minlength=n)
    assert counts.sum() == 10_000 and np.all(np.abs(counts / 10_000 - 1 / n) < 0.02)

    partial = EpsilonGreedy(n, EpsilonSchedule(epsilon=0.3, method="none"), rng=2)
    actions = partial.select(np.full(20_000, 3))
    assert actions.shape == (20_000,)
    # A random action is the greedy one 1/n of the time.
    assert np.mean(actions != 3) == pytest.approx(0.3 * (1 - 1 / n), abs=0.015)


def test_epsilon_greedy_follows_its_schedule_and_resumes():
    schedule = EpsilonSchedule(epsilon=1.0, epsilon_decay=0.5, epsilon_decay_per_step=True)
    selector = EpsilonGreedy(1053, schedule, rng=3)
    selector.select(0)
    schedule.step()
    schedule.step()
    assert all(selector.select(7) == 7 for _ in range(200))

    resumed = EpsilonGreedy(1053, EpsilonSchedule(epsilon=1.0, epsilon_decay=0.001), rng=4)
    original = EpsilonGreedy(1053, EpsilonSchedule(epsilon=1.0, epsilon_decay=0.001), rng=5)
    for _ in range(10):
        original.select(0)
        original.schedule.step()
    resumed.load_state_dict(json.loads(json.dumps(original.state_dict())))
    assert [original.select(0) for _ in range(50)] == [resumed.select(0) for _ in range(50)]


def test_random_brake_weights_random_actions_over_the_control_grid():
    table = DiscretizeControls(_GridEnv(), 13, 9, 9)
    weights = brake_weights((13, 9, 9), 0.1)
    assert weights.shape == (1053,) and weights.sum() == pytest.approx(1.0)
    explorer = EpsilonGreedy(1053, EpsilonSchedule(epsilon=1.0, method="none"), rng=8,
                             weights=weights)
    controls = table.table[explorer.select(np.zeros(40_000, np.int64))]
    braking = controls[:, 2] > 0
    assert braking.mean() == pytest.approx(0.1, abs=0.01)
    # braking levels alike, steer and accel still uniform over their levels
    assert np.abs(np.bincount(np.round(controls[braking, 2] * 8).astype(int), minlength=9)[1:]
                  / braking.sum() - 1 / 8).max() < 0.03
    assert controls[:, 1].mean() == pytest.approx(0.5, abs=0.01)
    assert np.abs(np.bincount(np.round((controls[:, 0] + 1) * 6).astype(int), minlength=13)
                  / 40_000 - 1 / 13).max() < 0.01
    # uniform over the grid, a random action brakes 8 times in 9
    uniform = EpsilonGreedy(1053, EpsilonSchedule(epsilon=1.0, method="none"), rng=9)
    assert (table.table[uniform.select(np.zeros(20_000, np.int64))][:, 2] > 0).mean() \
        == pytest.approx(8 / 9, abs=0.01)


@pytest.mark.parametrize("bad", [dict(random_brake=1.5), dict(levels=(13, 9, 1))])
def test_brake_weights_refuses_what_it_cannot_weigh(bad):
    with pytest.raises(ValueError, match="random_brake"):
        brake_weights(bad.get("levels", (13, 9, 9)), bad.get("random_brake", 0.1))


def test_epsilon_greedy_refuses_weights_of_another_size():
    with pytest.raises(ValueError, match="weights must be 5"):
        EpsilonGreedy(5, EpsilonSchedule(epsilon=1.0), rng=0, weights=np.ones(4))


class _GridEnv(gym.Env):
    """Just enough of an env for `DiscretizeControls` to build its table."""

    action_space = gym.spaces.Box(-1, 1, (3,))
    observation_space = gym.spaces.Box(0, 1, (1,))


def test_the_dqn_agent_explores_with_random_brake():
    from pixeldrive.agents import make_agent
    from pixeldrive.config import load_config

    cfg = load_config("d3qn", {"strategy.random_brake": 0.2, "strategy.epsilon_decay": 0.0,
                               "network.width": 0.25, "network.features": 32,
                               "network.hidden": 32})
    agent = make_agent(cfg, (4, 128, 128), 1053, "cpu", np.random.default_rng(0))
    obs = np.zeros((4, 128, 128), np.uint8)
    brakes = np.array([agent.act(obs, explore=True) % 9 for _ in range(4000)])
    assert (brakes > 0).mean() == pytest.approx(0.2, abs=0.025)


def test_random_brake_sampling_makes_sample_brake_at_its_rate():
    from pixeldrive.envs.wrappers import RandomBrakeSampling

    grid = DiscretizeControls(_GridEnv(), 13, 9, 9)
    env = RandomBrakeSampling(grid, (13, 9, 9), 0.1, seed=0)
    assert isinstance(env.action_space, gym.spaces.Discrete) and env.action_space.n == 1053
    drawn = np.array([env.action_space.sample() for _ in range(20_000)])
    assert (grid.table[drawn][:, 2] > 0).mean() == pytest.approx(0.1, abs=0.01)
    with pytest.raises(ValueError, match="not Discrete"):
        RandomBrakeSampling(DiscretizeControls(_GridEnv(), 5, 3, 3), (13, 9, 9), 0.1)


def run_lengths(actions) -> list[int]:
    runs, n = [], 1
    for a, b in zip(actions, actions[1:], strict=False):
        if a == b:
            n += 1
        else:
            runs.append(n)
            n = 1
    return runs + [n]


def test_random_hold_keeps_random_actions_for_zeta_drawn_runs():
    always = EpsilonSchedule(epsilon=1.0, method="none")
    # a million actions, so two runs in a row almost never draw the same one
    plain = EpsilonGreedy(10**6, always, rng=0)
    assert np.mean(run_lengths([plain.explore() for _ in range(5000)])) < 1.001
    held = EpsilonGreedy(10**6, always, rng=0, hold=2.0, max_hold=8)
    runs = run_lengths([held.explore() for _ in range(20_000)])
    assert max(runs) == 8
    # zeta(2) capped at 8: P(1) = 1/(1·ζ(2)) ≈ 0.61, mean ≈ 1.65
    assert np.mean(np.array(runs) == 1) == pytest.approx(0.61, abs=0.03)
    assert np.mean(runs) == pytest.approx(sum(1 / k for k in range(1, 8)) / 1.6449
                                          + 8 * (1 - sum(1 / k**2 for k in range(1, 8)) / 1.6449),
                                          rel=0.05)
    never = EpsilonGreedy(10, EpsilonSchedule(epsilon=0.0, method="none"), rng=0, hold=2.0)
    assert all(never.explore() is None for _ in range(100))


def test_a_hold_ends_with_the_episode_and_survives_a_resume():
    always = EpsilonSchedule(epsilon=1.0, method="none")
    a = EpsilonGreedy(1053, always, rng=3, hold=1.2, max_hold=50)
    first = a.explore()
    while a._left == 0:  # find a draw that holds
        first = a.explore()
    b = EpsilonGreedy(1053, EpsilonSchedule(epsilon=1.0, method="none"), rng=99, hold=1.2,
                      max_hold=50)
    b.load_state_dict(json.loads(json.dumps(a.state_dict())))
    assert b.explore() == a.explore() == first
    assert [b.explore() for _ in range(30)] == [a.explore() for _ in range(30)]
    a.end_hold()
    assert a._left == 0


@pytest.mark.parametrize("kwargs", [dict(hold=1.0), dict(hold=2.0, max_hold=0)])
def test_random_hold_refuses_bad_settings(kwargs):
    with pytest.raises(ValueError, match="hold"):
        EpsilonGreedy(5, EpsilonSchedule(epsilon=1.0), rng=0, **kwargs)
