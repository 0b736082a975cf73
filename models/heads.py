"""Heads that map encoder features to Q values or controller actions.

Each head takes a feature batch ``(B, in_features)`` so an algorithm can run an encoder
once and feed the same features to several heads.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from .utils import check_batch_norm_batch, check_batch_vectors, check_same_batch

# The controller action layout the actor emits: steer in [-1, 1], accel and brake in [0, 1].
ACTION_DIM = 3
STEER, ACCEL, BRAKE = 0, 1, 2

# DDPG (Lillicrap et al.) starts the output layers near zero so that early actions sit in
# the middle of their ranges and early Q estimates are small.
FINAL_LAYER_INIT = 3e-3


def _init_small_uniform(layer: nn.Linear, bound: float = FINAL_LAYER_INIT) -> None:
    nn.init.uniform_(layer.weight, -bound, bound)
    nn.init.uniform_(layer.bias, -bound, bound)


def _mlp(in_features: int, hidden: int | None, out_features: int) -> nn.Sequential:
    if hidden is None:
        return nn.Sequential(nn.Linear(in_features, out_features))
    return nn.Sequential(nn.Linear(in_features, hidden), nn.ReLU(), nn.Linear(hidden, out_features))


def _check_sizes(name: str, **sizes: int | None) -> None:
    for key, value in sizes.items():
        if value is not None and value < 1:
            raise ValueError(f"{name}: {key} must be at least 1, got {value}")


class QHead(nn.Module):
    """Q values for every discrete action: ``(B, in_features) -> (B, n_actions)``.

    A single linear layer, or ``in_features -> hidden -> n_actions`` with ReLU when
    ``hidden`` is given.
    """

    def __init__(self, features: int, n_actions: int = 1053, hidden: int | None = None) -> None:
        super().__init__()
        _check_sizes("QHead", features=features, n_actions=n_actions, hidden=hidden)
        self.net = _mlp(features, hidden, n_actions)
        self.in_features = features
        self.n_actions = n_actions
        self.hidden = hidden

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        check_batch_vectors("QHead", features, self.in_features, what="features")
        return self.net(features)


class DuelingQHead(nn.Module):
    """Dueling Q head (Wang et al.): ``Q = V + A - mean_a(A)``.

    The mean-subtraction makes V and A identifiable: the mean over actions of ``Q - V``
    is zero. ``(B, in_features) -> (B, n_actions)``; ``streams`` returns ``(V, A)`` with
    shapes ``(B, 1)`` and ``(B, n_actions)``.
    """

    def __init__(self, features: int, n_actions: int = 1053, hidden: int | None = 512) -> None:
        super().__init__()
        _check_sizes("DuelingQHead", features=features, n_actions=n_actions, hidden=hidden)
        self.value = _mlp(features, hidden, 1)
        self.advantage = _mlp(features, hidden, n_actions)
        self.in_features = features
        self.n_actions = n_actions
        self.hidden = hidden

    def streams(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        check_batch_vectors("DuelingQHead", features, self.in_features, what="features")
        return self.value(features), self.advantage(features)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        value, advantage = self.streams(features)
        return value + advantage - advantage.mean(dim=1, keepdim=True)


def release_throttle(actions: torch.Tensor) -> torch.Tensor:
    """``(B, 3)`` actions with the throttle scaled by ``1 − brake``.

    The car's engine and brakes add up (at 20 m/s a full throttle under half brake still
    speeds the car up), so a policy that brakes without lifting off barely slows. Applied to
    the actor's squashed outputs, this keeps the two pedals from working against each other.
    It scales, so it is applied once; `limit_throttle` keeps noisy actions in the same set.
    """
    scaled = actions[:, ACCEL : ACCEL + 1] * (1.0 - actions[:, BRAKE : BRAKE + 1])
    return torch.cat([actions[:, :ACCEL], scaled, actions[:, BRAKE:]], dim=1)


def limit_throttle(actions: torch.Tensor) -> torch.Tensor:
    """``(B, 3)`` actions with the throttle capped at ``1 − brake``: the set that
    `release_throttle` maps onto, and a no-op on actions already in it — for actions with
    noise added after the actor."""
    capped = torch.minimum(actions[:, ACCEL : ACCEL + 1], 1.0 - actions[:, BRAKE : BRAKE + 1])
    return torch.cat([actions[:, :ACCEL], capped, actions[:, BRAKE:]], dim=1)


def head_body(features: int, hidden: int | None, batch_norm: bool
               ) -> tuple[nn.Sequential, int]:
    """An actor or critic head's layers before its output: ``features -> hidden`` (ReLU), with a
    BatchNorm1d before the ReLU (or on the input when ``hidden`` is None); and their width."""
    layers: list[nn.Module] = []
    size = features
    if hidden is not None:
        layers.append(nn.Linear(features, hidden))
        size = hidden
    if batch_norm:
        layers.append(nn.BatchNorm1d(size))
    if hidden is not None:
        layers.append(nn.ReLU())
    return nn.Sequential(*layers), size


class ActorHead(nn.Module):
    """Deterministic policy head: ``(B, in_features) -> (B, 3)`` = (steer, accel, brake).

    Layers: ``in_features -> hidden`` (ReLU) ``-> 3``, or a single linear layer when
    ``hidden`` is None. With ``batch_norm`` a BatchNorm1d sits before the last layer (on the
    hidden pre-activations, or on the input features when ``hidden`` is None). Steer is
    squashed with tanh into [-1, 1]; accel and brake with a sigmoid into [0, 1]. The last
    layer starts with weights in +-3e-3 and its biases at ``initial_action`` (through the
    inverse squashing), so a fresh actor steers near 0 and, by default, presses accel at
    0.7 and brake at 0.05: with both pedals at 0.5 the brakes win and an untrained car
    never moves, which starves exploration of anything to learn from.

    With ``brake_releases_throttle`` the squashed throttle is scaled by ``1 − brake``, so
    the actor cannot press both pedals at once: a gradient that asks for more brake takes
    the throttle off with it (see `release_throttle`).

    With batch norm the head needs a batch of at least 2 in train mode; act in eval mode.
    """

    def __init__(self, features: int, hidden: int | None = 600, batch_norm: bool = False,
                 initial_action: tuple[float, float, float] = (0.0, 0.7, 0.05),
                 brake_releases_throttle: bool = False) -> None:
        super().__init__()
        _check_sizes("ActorHead", features=features, hidden=hidden)
        steer0, accel0, brake0 = initial_action
        if not (-1 < steer0 < 1 and 0 < accel0 < 1 and 0 < brake0 < 1):
            raise ValueError(f"ActorHead initial_action must lie inside the action ranges "
                             f"(open intervals), got {initial_action}")
        self.body, size = head_body(features, hidden, batch_norm)
        self.out = nn.Linear(size, ACTION_DIM)
        _init_small_uniform(self.out)
        with torch.no_grad():
            self.out.bias.copy_(torch.tensor([
                math.atanh(steer0), math.log(accel0 / (1 - accel0)),
                math.log(brake0 / (1 - brake0))]))
        self.in_features = features
        self.hidden = hidden
        self.batch_norm = batch_norm
        self.action_dim = ACTION_DIM
        self.brake_releases_throttle = brake_releases_throttle

    def squash(self, raw: torch.Tensor) -> torch.Tensor:
        """Map unbounded ``(B, 3)`` outputs into the controller ranges."""
        steer = torch.tanh(raw[:, STEER : STEER + 1])
        pedals = torch.sigmoid(raw[:, ACCEL : BRAKE + 1])
        actions = torch.cat([steer, pedals], dim=1)
        return release_throttle(actions) if self.brake_releases_throttle else actions

    def raw(self, features: torch.Tensor) -> torch.Tensor:
        """The outputs before squashing, ``(B, 3)``: what a saturation penalty acts on."""
        check_batch_vectors("ActorHead", features, self.in_features, what="features")
        check_batch_norm_batch("ActorHead", self, features, self.batch_norm)
        return self.out(self.body(features))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.squash(self.raw(features))


class CriticHead(nn.Module):
    """Action-value head: ``(B, in_features), (B, action_dim) -> (B, 1)``.

    Features and action are concatenated, then ``-> hidden`` (ReLU) ``-> 1``; a single
    linear layer when ``hidden`` is None. With ``batch_norm`` a BatchNorm1d sits before the
    last layer. The output keeps a trailing dimension of 1 — one scalar Q per sample — so
    TD targets built from ``(B, 1)`` rewards and done flags broadcast elementwise; a ``(B,)``
    reward must be ``unsqueeze(1)``-ed first, or the subtraction broadcasts to ``(B, B)``.
    """

    def __init__(
        self,
        features: int,
        action_dim: int = ACTION_DIM,
        hidden: int | None = 600,
        batch_norm: bool = False,
    ) -> None:
        super().__init__()
        _check_sizes("CriticHead", features=features, action_dim=action_dim, hidden=hidden)
        self.body, size = head_body(features + action_dim, hidden, batch_norm)
        self.out = nn.Linear(size, 1)
        _init_small_uniform(self.out)
        self.in_features = features
        self.action_dim = action_dim
        self.hidden = hidden
        self.batch_norm = batch_norm

    def forward(self, features: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        check_batch_vectors("CriticHead", features, self.in_features, what="features")
        check_batch_vectors("CriticHead", action, self.action_dim, what="action")
        check_same_batch("CriticHead", features, action)
        check_batch_norm_batch("CriticHead", self, features, self.batch_norm)
        x = torch.cat([features, action.to(features.dtype)], dim=1)
        return self.out(self.body(x))


class BoxActorHead(nn.Module):
    """Deterministic policy head for any box of actions: ``(B, in_features) -> (B, D)`` in
    ``[low, high]`` per dimension (tanh scaled onto the box), for gymnasium envs whose
    actions are not the car's controls (LunarLanderContinuous: 2 engines, BipedalWalker:
    4 torques). Same layers and small last-layer start as `ActorHead`, so a fresh actor
    acts near the middle of the box."""

    def __init__(self, features: int, low, high, hidden: int | None = None,
                 batch_norm: bool = False) -> None:
        super().__init__()
        low_t = torch.as_tensor(low, dtype=torch.float32).reshape(-1)
        high_t = torch.as_tensor(high, dtype=torch.float32).reshape(-1)
        if low_t.shape != high_t.shape or not bool(torch.all(high_t > low_t)):
            raise ValueError(f"BoxActorHead: low {low_t.tolist()} and high {high_t.tolist()} "
                             "must have one bound each per dimension, low < high")
        if not bool(torch.all(torch.isfinite(low_t) & torch.isfinite(high_t))):
            raise ValueError("BoxActorHead: the action box must be bounded (finite low/high)")
        _check_sizes("BoxActorHead", features=features, hidden=hidden)
        self.body, size = head_body(features, hidden, batch_norm)
        self.out = nn.Linear(size, len(low_t))
        _init_small_uniform(self.out)
        # buffers: they travel with .to(device) and into the checkpoint
        self.register_buffer("centre", (high_t + low_t) / 2)
        self.register_buffer("half_range", (high_t - low_t) / 2)
        self.in_features = features
        self.hidden = hidden
        self.batch_norm = batch_norm
        self.action_dim = len(low_t)
        self.brake_releases_throttle = False

    def squash(self, raw: torch.Tensor) -> torch.Tensor:
        return self.centre + self.half_range * torch.tanh(raw)

    def raw(self, features: torch.Tensor) -> torch.Tensor:
        check_batch_vectors("BoxActorHead", features, self.in_features, what="features")
        check_batch_norm_batch("BoxActorHead", self, features, self.batch_norm)
        return self.out(self.body(features))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.squash(self.raw(features))
