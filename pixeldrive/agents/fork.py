"""TD3-FORK (Wei & Ying, "FORK: A Forward-Looking Actor for Model-Free Reinforcement
Learning", 2021): TD3 whose actor also looks ahead through a learned model of the env.

Beside TD3's networks, a system network F(s, a) → s' (smooth-L1 loss) and a reward network
R(s, a, s') → r (MSE) learn from every replay batch. While the system network's loss is under
`fork.threshold` (its forecasts are worth following), the actor loss gains the forecast value

    −Q1(s, π(s)) − w · mean[ Σ_{k<H} γ^k R(ŝ_k, π(ŝ_k), ŝ_{k+1}) + γ^H Q1(ŝ_H, π(ŝ_H)) ],

ŝ_0 = s, ŝ_{k+1} = F(ŝ_k, π(ŝ_k)), w = `fork.weight`, H = `fork.horizon` (2 as in the
paper's TD3-FORK). The forecast states are taken as given (detached): the actor's gradient
reaches it through its actions at each forecast state, never through the models' weights,
which only their own losses train. State observations only: F forecasts state vectors.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

from pixeldrive.models.dynamics import RewardNetwork, SystemNetwork

from .base import batch_tensors, clip_and_step, make_optimizer
from .batch import Batch
from .td3 import TD3Agent

Tensor = torch.Tensor


def forecast_value(obs: Tensor, policy: Callable[[Tensor], Tensor],
                   system: Callable[[Tensor, Tensor], Tensor],
                   reward: Callable[[Tensor, Tensor, Tensor], Tensor],
                   q: Callable[[Tensor, Tensor], Tensor], gamma: float, horizon: int) -> Tensor:
    """Per sample, the forecast return of following `policy` for `horizon` model steps from
    `obs`, then `q`: Σ γ^k R(ŝ_k, a_k, ŝ_{k+1}) + γ^H Q(ŝ_H, a_H), `(B,)`."""
    state, value, discount = obs, torch.zeros(obs.shape[0], device=obs.device), 1.0
    for _ in range(horizon):
        action = policy(state)
        next_state = system(state, action).detach()
        value = value + discount * reward(state, action, next_state)
        state, discount = next_state, discount * gamma
    return value + discount * q(state, policy(state)).reshape(-1)


def system_loss(system: nn.Module, obs: Tensor, actions: Tensor, next_obs: Tensor) -> Tensor:
    return nn.functional.smooth_l1_loss(system(obs, actions), next_obs.float())


def reward_loss(reward: nn.Module, obs: Tensor, actions: Tensor, next_obs: Tensor,
                rewards: Tensor) -> Tensor:
    return nn.functional.mse_loss(reward(obs, actions, next_obs), rewards.float())


class FORKAgent(TD3Agent):
    def __init__(self, cfg, obs_shape, device="cpu", rng=None, action_bounds=None):
        if len(obs_shape) != 1:
            raise ValueError(f"fork: its system network forecasts state vectors; the env's "
                             f"observations are {tuple(obs_shape)} (use obs_type: state or a "
                             "gym: env with vector observations)")
        super().__init__(cfg, obs_shape, device, rng, action_bounds)
        f = cfg.fork
        state_dim, action_dim = obs_shape[0], len(self.action_low)
        self.system = SystemNetwork(state_dim, action_dim, f.system_hidden).to(self.device)
        self.reward_model = RewardNetwork(state_dim, action_dim, f.reward_hidden).to(self.device)
        model_opt = cfg.optimizers()["critic"].model_copy(
            update={"learning_rate": f.learning_rate, "final_learning_rate": None,
                    "decay_steps": None})
        self.system_optimizer = make_optimizer(self.system.parameters(), model_opt)
        self.reward_optimizer = make_optimizer(self.reward_model.parameters(), model_opt)
        self.forecasting = False  # the system loss was under the threshold at the last update

    def update(self, batch: Batch, policy_gradient: bool = True) -> dict[str, float]:
        b = batch_tensors(batch, self.device)
        obs, actions, next_obs = b["obs"], b["actions"].float(), b["next_obs"]
        s_loss = system_loss(self.system, obs, actions, next_obs)
        clip_and_step(s_loss, self.system_optimizer, list(self.system.parameters()),
                      self.cfg.clip_grad_norm)
        r_loss = reward_loss(self.reward_model, obs, actions, next_obs, b["rewards"])
        clip_and_step(r_loss, self.reward_optimizer, list(self.reward_model.parameters()),
                      self.cfg.clip_grad_norm)
        threshold = self.cfg.fork.threshold
        self.forecasting = threshold is None or s_loss.item() < threshold
        metrics = super().update(batch, policy_gradient)
        return {**metrics, "system_loss": s_loss.item(), "reward_loss": r_loss.item(),
                "forecasting": float(self.forecasting)}

    def _q1(self, obs: Tensor, actions: Tensor) -> Tensor:
        """Q1 scoring the actor's actions, no gradient into the critic's encoder."""
        return self._actor_q(self.ac.critic.encode(obs, detach=True), actions)

    def _forecast_actor_loss(self, obs: Tensor) -> Tensor | None:
        f = self.cfg.fork
        if not (self.forecasting and f.weight):
            return None
        ac = self.ac

        def policy(s: Tensor) -> Tensor:
            return ac.actor(s, detach_features=ac.shares_encoder)

        value = forecast_value(obs, policy, self.system, self.reward_model, self._q1,
                               self.cfg.discount_factor, f.horizon)
        return -f.weight * value.mean()

    def modules(self) -> dict[str, nn.Module]:
        return {**super().modules(), "system": self.system, "reward": self.reward_model}

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {**super().optimizers(), "system": self.system_optimizer,
                "reward": self.reward_optimizer}
