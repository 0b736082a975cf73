"""DDPG/TD3 out of the early traps: random controls before the first update
(`strategy.random_start`, with `random_brake`), and the actor's `saturation_penalty`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from training_testlib import make_config

from pixeldrive.agents import make_agent
from pixeldrive.agents.batch import Batch
from pixeldrive.agents.ddpg import SATURATION_AT, saturation
from pixeldrive.train import Trainer

OBS = (2, 56, 56)


def agent_for(algorithm: str, **overrides):
    cfg = make_config(algorithm, **overrides)
    return make_agent(cfg, OBS, None, "cpu", np.random.default_rng(0))


def batch(rng: np.random.Generator, size: int = 16) -> Batch:
    obs = rng.integers(0, 256, (size, *OBS), dtype=np.uint8)
    return Batch(obs=obs, actions=rng.uniform([-1, 0, 0], [1, 1, 1], (size, 3)).astype(np.float32),
                 rewards=rng.normal(size=size).astype(np.float32), next_obs=obs[::-1].copy(),
                 terminated=np.zeros(size, np.float32), discounts=np.full(size, 0.5, np.float32),
                 indices=np.arange(size))


@pytest.mark.parametrize("random_brake", [None, 0.1])
def test_random_actions_cover_the_box_and_brake_as_often_as_asked(random_brake) -> None:
    overrides = {"strategy.random_start": True}
    if random_brake is not None:
        overrides["strategy.random_brake"] = random_brake
    agent = agent_for("td3", **overrides)
    a = np.stack([agent.random_action() for _ in range(4000)])
    assert a.shape == (4000, 3) and a.dtype == np.float32
    assert a[:, 0].min() < -0.95 and a[:, 0].max() > 0.95  # every steering angle
    assert 0.0 <= a[:, 1:].min() and a[:, 1:].max() <= 1.0
    pressed = float(np.mean(a[:, 2] > 0))
    if random_brake is None:
        assert pressed > 0.99 and abs(a[:, 2].mean() - 0.5) < 0.03  # uniform brake
    else:
        assert abs(pressed - random_brake) < 0.02
        assert abs(a[a[:, 2] > 0, 2].mean() - 0.5) < 0.05  # pressed: uniformly


class CountingActs:
    """Counts the exploring calls of an agent's `act`."""

    def __init__(self, agent) -> None:
        self.explore_calls = 0
        self._act = agent.act
        agent.act = self

    def __call__(self, obs, explore):
        self.explore_calls += int(explore)
        return self._act(obs, explore)


@pytest.mark.parametrize("random_start", [False, True])
def test_random_start_acts_at_random_until_the_first_update(run_dir: Path,
                                                            random_start: bool) -> None:
    cfg = make_config("td3", total_steps=150, start_training_at=100, training_interval=1,
                      **{"strategy.random_start": random_start})
    trainer = Trainer(cfg, run_dir)
    counter = CountingActs(trainer.agent)
    result = trainer.train()
    assert result["steps"] == 150 and result["updates"] == 51
    # the update at step 100 ends the random start: the policy acts from step 101 on
    assert counter.explore_calls == (50 if random_start else 150)


def test_a_resumed_run_does_not_start_at_random_again(run_dir: Path) -> None:
    overrides = {"strategy.random_start": True, "start_training_at": 50, "training_interval": 1}
    Trainer(make_config("td3", total_steps=80, **overrides), run_dir).train()
    resumed = Trainer(make_config("td3", total_steps=120, **overrides), run_dir, resume=True)
    counter = CountingActs(resumed.agent)
    resumed.train()
    assert counter.explore_calls == 40


def test_saturation_is_zero_inside_the_working_range_and_grows_past_it() -> None:
    inside = torch.tensor([[-SATURATION_AT, 0.0, SATURATION_AT - 0.1]])
    assert saturation(inside).item() == 0.0
    assert saturation(torch.tensor([[SATURATION_AT + 1, 0.0, 0.0]])).item() == pytest.approx(1 / 3)
    assert saturation(torch.tensor([[-SATURATION_AT - 2, 0.0, 0.0]])).item() == pytest.approx(4 / 3)


@pytest.mark.parametrize("penalty", [0.0, 1.0])
def test_the_penalty_pulls_a_saturated_actor_back(penalty: float) -> None:
    # plain SGD: without the penalty, a steer saturated at raw 10 gets tanh'(10) ≈ 8e-9 of the
    # critic's gradient and stays; with it, it is pulled back toward the working range
    sgd = {"optimizer": "sgd", "learning_rate": 0.05}
    agent = agent_for("ddpg", saturation_penalty=penalty, actor_optimizer=sgd)
    head = agent.ac.actor.head
    with torch.no_grad():
        head.out.bias[0] = 10.0
    rng = np.random.default_rng(3)
    for _ in range(30):
        agent.update(batch(rng))
    moved = 10.0 - head.out.bias[0].item()
    if penalty:
        assert moved > 0.5
    else:
        assert abs(moved) < 1e-3


def test_the_td3_agent_pulses_the_brake_only_when_asked() -> None:
    obs = np.zeros(OBS, np.uint8)
    for pulse in (None, 0.1):
        overrides = {"strategy.sigma": 0.0}  # no noise: what differs from the policy is a pulse
        if pulse is not None:
            overrides.update({"strategy.brake_pulse": pulse, "strategy.brake_pulse_steps": 5})
        agent = agent_for("td3", **overrides)
        policy = agent.act(obs, explore=False)
        explored = np.array([agent.act(obs, explore=True) for _ in range(400)])
        changed = np.any(explored != policy, axis=1)
        if pulse is None:
            assert not changed.any()
            continue
        assert 0.15 < changed.mean() < 0.35  # 0.1 × 3 / (1 + 0.1 × 3) ≈ 0.23 of the steps
        assert np.all(explored[changed, 1] == 0.0)  # throttle released
        assert np.all(explored[changed, 0] == policy[0])  # steering left to the policy


@pytest.mark.parametrize("algorithm", ["ddpg", "td3"])
def test_with_brake_releases_throttle_no_action_presses_both_pedals(algorithm: str) -> None:
    obs = np.zeros(OBS, np.uint8)
    agent = agent_for(algorithm, **{"network.brake_releases_throttle": True,
                                    "strategy.random_start": True, "strategy.random_brake": 0.5,
                                    "strategy.sigma": [0.3, 0.3, 0.6]})
    head = agent.ac.actor.head
    with torch.no_grad():
        head.out.bias.copy_(torch.tensor([0.0, 3.0, 0.0]))  # throttle 0.95, brake 0.5
    policy = agent.act(obs, explore=False)
    assert abs(policy[1] - 0.95 * 0.5) < 0.02  # the actor's own output: throttle × (1 − brake)
    explored = np.array([agent.act(obs, explore=True) for _ in range(500)])
    randoms = np.array([agent.random_action() for _ in range(500)])
    for actions in (explored, randoms):
        assert np.all(actions[:, 1] <= 1 - actions[:, 2] + 1e-6)
        assert np.mean(actions[:, 2] > 0.3) > 0.2  # the noise still brakes hard, often
    # without the switch the same noise brakes on the throttle
    plain = agent_for(algorithm, **{"strategy.random_start": True, "strategy.random_brake": 0.5})
    randoms = np.array([plain.random_action() for _ in range(500)])
    assert np.any(randoms[:, 1] > 1 - randoms[:, 2] + 0.1)


def test_td3_target_smoothing_keeps_the_throttle_under_the_brake() -> None:
    agent = agent_for("td3", **{"network.brake_releases_throttle": True,
                                "td3.policy_noise": 0.5, "td3.noise_clip": 0.5})
    seen = []
    critic = agent.target.critic
    original = critic.q_from_features

    def record(features, actions):
        seen.append(actions.clone())
        return original(features, actions)

    critic.q_from_features = record
    with torch.no_grad():
        agent.target.actor.head.out.bias.copy_(torch.tensor([0.0, 3.0, 0.0]))
        agent._target_value(torch.from_numpy(batch(np.random.default_rng(1), 64).next_obs))
    a = seen[0]
    assert (a[:, 1] <= 1 - a[:, 2] + 1e-6).all()
    assert (a[:, 2] > 0.7).any()  # the smoothing noise did move the brake


@pytest.mark.parametrize("algorithm,key", [("d3qn", "network.brake_releases_throttle"),
                                           ("td3", "critic.brake_releases_throttle")])
def test_brake_releases_throttle_is_rejected_where_it_does_nothing(algorithm, key) -> None:
    with pytest.raises(ValueError, match=key):
        make_config(algorithm, **{key: True})
