"""TD3: DDPG with twin critics (clipped double Q), target policy smoothing and a delayed actor.

Only what differs from `DDPGAgent` is here: the twin target, the twin critic loss, and the
actor (with the target update) stepping once every `td3.policy_delay` critic updates.
"""

from __future__ import annotations

import torch

from pixeldrive.models.heads import limit_throttle

from .base import td_loss
from .ddpg import DDPGAgent


class TD3Agent(DDPGAgent):
    twin = True

    def _target_value(self, next_obs: torch.Tensor) -> torch.Tensor:
        t, p = self.target, self.cfg.td3
        f = self._critic_features(t, next_obs)
        actor_f = f[0] if t.shares_encoder else t.actor.encode(next_obs)
        next_a = t.actor.act_from_features(actor_f)
        # target policy smoothing: clipped noise on the target action
        noise = (torch.randn_like(next_a) * p.policy_noise).clamp(-p.noise_clip, p.noise_clip)
        low = torch.as_tensor(self.action_low, device=next_a.device)
        high = torch.as_tensor(self.action_high, device=next_a.device)
        next_a = torch.max(torch.min(next_a + noise, high), low)
        if self.cfg.network.brake_releases_throttle:
            next_a = limit_throttle(next_a)
        q1, q2 = t.critic.q_from_features(f, next_a)
        return torch.min(q1, q2).squeeze(1)

    def _critic_features(self, net, obs: torch.Tensor):
        f1, f2 = net.critic.encode(obs)
        return (f1, f2)

    def _critic_loss(self, f, actions: torch.Tensor, y: torch.Tensor):
        q1, q2 = self.ac.critic.q_from_features(f, actions)
        q1, q2 = q1.squeeze(1), q2.squeeze(1)
        loss = td_loss(q1, y, self.cfg.loss) + td_loss(q2, y, self.cfg.loss)
        return loss, q1.mean().item()

    def _actor_q(self, f, actions: torch.Tensor) -> torch.Tensor:
        return self.ac.critic.q1_from_features(f, actions)

    def _actor_due(self) -> bool:
        return self.updates % self.cfg.td3.policy_delay == 0
