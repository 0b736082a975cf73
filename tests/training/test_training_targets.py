"""Target networks follow the config: hard copies every `target_update_interval` updates, or
Polyak averaging at `soft_target_update_rate`; TD3 steps its actor every `policy_delay`."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from training_testlib import make_config

from pixeldrive.agents import make_agent
from pixeldrive.agents.batch import Batch

OBS = (2, 56, 56)


def batch(discrete: bool, rng: np.random.Generator, size: int = 16) -> Batch:
    obs = rng.integers(0, 256, (size, 2 * OBS[0], *OBS[1:]), dtype=np.uint8)
    actions = (rng.integers(0, 3, size) if discrete
               else rng.uniform([-1, 0, 0], [1, 1, 1], (size, 3)).astype(np.float32))
    return Batch(obs=obs[:, :OBS[0]], actions=actions,
                 rewards=rng.choice([-1.0, 1.0], size).astype(np.float32),
                 next_obs=obs[:, OBS[0]:], terminated=np.zeros(size, np.float32),
                 discounts=np.full(size, 0.5, np.float32), indices=np.arange(size))


def flat(module: torch.nn.Module) -> torch.Tensor:
    return torch.cat([p.detach().reshape(-1).clone() for p in module.parameters()])


def online_of(agent) -> torch.nn.Module:
    return agent.online if agent.discrete else agent.ac


def agent_for(algorithm: str, **overrides):
    cfg = make_config(algorithm, **overrides)
    return make_agent(cfg, OBS, 3 if cfg.discrete else None, "cpu", np.random.default_rng(0))


@pytest.mark.parametrize("algorithm", ["dqn", "d3qn", "ddpg", "td3"])
def test_hard_target_copies_every_interval(algorithm: str) -> None:
    interval = 4
    agent = agent_for(algorithm, soft_target_update_rate=None,
                      target_update_interval=interval)
    rng = np.random.default_rng(1)
    initial = flat(agent.target)
    for n in range(1, 2 * interval + 1):
        agent.update(batch(agent.discrete, rng))
        online, target = flat(online_of(agent)), flat(agent.target)
        if n < interval:
            assert torch.equal(target, initial), f"target moved after update {n} of {interval}"
            assert not torch.equal(online, initial)
        if n % interval == 0:
            assert torch.equal(target, online), f"no hard copy at update {n}"
            copied = target
        elif n > interval:
            assert torch.equal(target, copied), f"target moved between copies (update {n})"


@pytest.mark.parametrize("algorithm", ["dqn", "ddqn", "ddpg"])
def test_soft_target_update_is_polyak_averaging(algorithm: str) -> None:
    tau = 0.25
    agent = agent_for(algorithm, soft_target_update_rate=tau)
    rng = np.random.default_rng(2)
    before = flat(agent.target)
    agent.update(batch(agent.discrete, rng))
    after_online = flat(online_of(agent))
    expected = before + tau * (after_online - before)
    torch.testing.assert_close(flat(agent.target), expected, rtol=1e-5, atol=1e-6)


def test_td3_actor_and_targets_step_every_policy_delay() -> None:
    agent = agent_for("td3", **{"td3.policy_delay": 3})
    rng = np.random.default_rng(3)
    actor_head = agent.ac.actor.head
    for n in range(1, 7):
        actor_before, target_before = flat(actor_head), flat(agent.target)
        metrics = agent.update(batch(False, rng))
        actor_moved = not torch.equal(flat(actor_head), actor_before)
        target_moved = not torch.equal(flat(agent.target), target_before)
        due = n % 3 == 0
        assert actor_moved == due and target_moved == due, f"update {n}"
        assert ("actor_loss" in metrics) == due
