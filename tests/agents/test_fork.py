"""TD3-FORK: the model losses, the forecast value and the actor's look-ahead term, with known
answers worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from pixeldrive.agents.fork import FORKAgent, forecast_value, reward_loss, system_loss
from pixeldrive.agents.registry import ALGORITHMS
from pixeldrive.agents.replay import Batch
from pixeldrive.agents.td3 import TD3Agent
from pixeldrive.config import TrainConfig, validate_config

BOUNDS = ([-1.0, -1.0], [1.0, 1.0])  # a 2-D action box, as Lunar Lander's engines


def config(algorithm: str = "fork", **fork) -> TrainConfig:
    return validate_config({
        "algorithm": algorithm, "env": {"obs_type": "state"}, "discount_factor": 0.5,
        "loss": "mse", "clip_grad_norm": None, "soft_target_update_rate": 0.01,
        "network": {"hidden": None, "state_hidden": [8], "share_encoder": False},
        "critic": {"hidden": 8, "state_hidden": [8]},
        "strategy": {"method": "gaussian", "sigma": 0.1},
        "td3": {"policy_delay": 1},
        "actor_optimizer": {"optimizer": "sgd", "learning_rate": 0.1},
        "critic_optimizer": {"optimizer": "sgd", "learning_rate": 1e-9},
        "fork": {"system_hidden": [8], "reward_hidden": [8], **fork}}, "<fork test config>")


def batch(n: int = 4, dim: int = 3) -> Batch:
    rng = np.random.default_rng(3)
    f32 = lambda *s: rng.standard_normal(s).astype(np.float32)  # noqa: E731
    return Batch(obs=f32(n, dim), actions=rng.uniform(-1, 1, (n, 2)).astype(np.float32),
                 rewards=f32(n), next_obs=f32(n, dim), terminated=np.zeros(n, np.float32),
                 discounts=np.full(n, 0.5, np.float32), indices=np.arange(n))


class Constant(nn.Module):
    def __init__(self, value: float) -> None:
        super().__init__()
        self.value = value

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        return torch.full_like(inputs[-1][:, :1], self.value).squeeze(1)


def test_fork_is_one_registry_line_beside_td3() -> None:
    assert ALGORITHMS["fork"].agent_class() is FORKAgent and not ALGORITHMS["fork"].discrete


def test_the_system_and_reward_losses_on_a_tiny_batch() -> None:
    # F predicts 0 for every component: smooth-L1 of (0.5, 2.0) is (0.5·0.5², 2.0 − 0.5)
    # = (0.125, 1.5), mean 0.8125
    def zero_system(s, a):
        return torch.zeros_like(s)

    s, a, s2 = torch.zeros(1, 2), torch.zeros(1, 2), torch.tensor([[0.5, 2.0]])
    assert system_loss(zero_system, s, a, s2).item() == pytest.approx(0.8125)
    # R predicts 0: MSE against rewards (1, −3) is (1 + 9) / 2 = 5
    loss = reward_loss(Constant(0.0), torch.zeros(2, 2), torch.zeros(2, 2), torch.zeros(2, 2),
                       torch.tensor([1.0, -3.0]))
    assert loss.item() == pytest.approx(5.0)


def toy_forecast(horizon: int) -> float:
    # π(s) = 2s, F(s, a) = s + a, R(s, a, s') = s' − s (= a), Q(s, a) = 10s + a, γ = 0.5
    return forecast_value(torch.tensor([[1.0]]), lambda s: 2 * s, lambda s, a: s + a,
                          lambda s, a, s2: (s2 - s).squeeze(1), lambda s, a: 10 * s + a,
                          0.5, horizon).item()


def test_the_forecast_value_by_hand() -> None:
    # s0 = 1: a0 = 2, ŝ1 = 3, r1 = 2; a1 = 6, ŝ2 = 9, r2 = 6; a2 = 18, Q(9, 18) = 108
    # H = 2: 2 + 0.5·6 + 0.25·108 = 32;  H = 1: 2 + 0.5·Q(3, 6) = 2 + 0.5·36 = 20
    assert toy_forecast(2) == pytest.approx(32.0)
    assert toy_forecast(1) == pytest.approx(20.0)


def actor_after_one_update(cls, cfg: TrainConfig) -> list[torch.Tensor]:
    torch.manual_seed(0)
    agent = cls(cfg, (3,), "cpu", np.random.default_rng(0), action_bounds=BOUNDS)
    agent.update(batch())
    return [p.detach().clone() for p in agent.ac.actor.parameters()]


def same(a: list[torch.Tensor], b: list[torch.Tensor]) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a, b, strict=True))


def test_a_zero_weight_or_an_untrusted_model_leaves_td3s_actor_update() -> None:
    td3 = actor_after_one_update(TD3Agent, config("td3"))
    assert same(actor_after_one_update(FORKAgent, config(weight=0.0, threshold=None)), td3)
    # a system loss above a tiny threshold: the forecast stays off
    assert same(actor_after_one_update(FORKAgent, config(threshold=1e-9)), td3)
    # on, it moves the actor elsewhere
    assert not same(actor_after_one_update(FORKAgent, config(threshold=None)), td3)


def test_the_actor_loss_adds_the_weighted_forecast(monkeypatch) -> None:
    # with the models and the critic swapped for known functions, the FORK term of the actor
    # loss is −w · mean(forecast_value): check it against forecast_value computed apart
    torch.manual_seed(0)
    agent = FORKAgent(config(weight=0.5, threshold=None), (3,), "cpu",
                      np.random.default_rng(0), action_bounds=BOUNDS)
    obs = torch.from_numpy(batch().obs)
    agent.forecasting = True
    term = agent._forecast_actor_loss(obs)
    expected = forecast_value(obs, agent.ac.actor, agent.system, agent.reward_model, agent._q1,
                              0.5, 2)
    assert term.item() == pytest.approx(-0.5 * expected.mean().item(), rel=1e-6)
    # and a gradient reaches the actor through it
    term.backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0
               for p in agent.ac.actor.parameters())


def test_fork_needs_state_vectors() -> None:
    with pytest.raises(ValueError, match="state vectors"):
        FORKAgent(config(), (4, 64, 64), "cpu", np.random.default_rng(0))


def test_fork_saves_its_models_and_their_optimizers() -> None:
    agent = FORKAgent(config(), (3,), "cpu", np.random.default_rng(0), action_bounds=BOUNDS)
    assert {"system", "reward"} <= set(agent.modules()) and \
        {"system", "reward"} <= set(agent.optimizers())
    metrics = agent.update(batch())
    assert metrics["system_loss"] > 0 and metrics["reward_loss"] > 0
