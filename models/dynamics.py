"""Learned models of an env for a forward-looking actor (FORK, Wei & Ying 2021): a system
network (s, a) → s' and a reward network (s, a, s') → r, both MLPs on state vectors."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from .encoders import StateEncoder
from .utils import check_batch_vectors, check_same_batch


class SystemNetwork(nn.Module):
    """Next-state forecast: ``(B, state_dim), (B, action_dim) -> (B, state_dim)``."""

    def __init__(self, state_dim: int, action_dim: int, hidden: Sequence[int] = (400, 300)
                 ) -> None:
        super().__init__()
        self.trunk = StateEncoder(state_dim + action_dim, hidden)
        self.out = nn.Linear(self.trunk.features, state_dim)
        self.state_dim, self.action_dim = state_dim, action_dim

    def forward(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        check_batch_vectors("SystemNetwork", state, self.state_dim, what="state")
        check_batch_vectors("SystemNetwork", action, self.action_dim, what="action")
        check_same_batch("SystemNetwork", state, action)
        return self.out(self.trunk(torch.cat([state.float(), action.float()], dim=1)))


class RewardNetwork(nn.Module):
    """Reward forecast: ``(B, state_dim), (B, action_dim), (B, state_dim) -> (B,)``."""

    def __init__(self, state_dim: int, action_dim: int, hidden: Sequence[int] = (256, 256)
                 ) -> None:
        super().__init__()
        self.trunk = StateEncoder(2 * state_dim + action_dim, hidden)
        self.out = nn.Linear(self.trunk.features, 1)
        self.state_dim, self.action_dim = state_dim, action_dim

    def forward(self, state: torch.Tensor, action: torch.Tensor, next_state: torch.Tensor
                ) -> torch.Tensor:
        check_batch_vectors("RewardNetwork", state, self.state_dim, what="state")
        check_batch_vectors("RewardNetwork", action, self.action_dim, what="action")
        check_batch_vectors("RewardNetwork", next_state, self.state_dim, what="next_state")
        check_same_batch("RewardNetwork", state, action)
        x = torch.cat([state.float(), action.float(), next_state.float()], dim=1)
        return self.out(self.trunk(x)).squeeze(1)
