"""Composite networks: an encoder plus a head, and the actor/critic pairs for DDPG and TD3.

Encoder sharing is decided by the caller: pass the same encoder instance to an ``Actor``
and a ``Critic`` to share it, or two instances to keep them apart. With a shared encoder
the usual recipe (SAC-AE, DrQ) is that the critic loss trains the encoder and the actor
loss does not. Pass ``detach_features=True`` on the actor-loss path (both to the actor
and to the critic that scores the actor's action) so no gradient from that loss reaches
the encoder, and build the actor optimizer from ``ActorCritic.actor_parameters()``, which
leaves out the encoder the critic owns.

A state_dict of a network with a shared encoder holds the same tensor under two names;
``safetensors.torch.save_file`` refuses such aliases, so save those networks with
``safetensors.torch.save_model`` / ``load_model``, which store each tensor once.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

from .heads import ActorHead, CriticHead


def _check_compatible(name: str, encoder: nn.Module, head: nn.Module) -> None:
    features = getattr(encoder, "features", None)
    if not isinstance(features, int):
        raise ValueError(
            f"{name} needs an encoder with an integer .features attribute, "
            f"got {type(encoder).__name__}"
        )
    if features != head.in_features:
        raise ValueError(
            f"{name}: encoder outputs {features} features but the head expects {head.in_features}"
        )


def _encode(encoder: nn.Module, obs: torch.Tensor, detach: bool) -> torch.Tensor:
    if detach:
        # No graph is needed for features that will be detached anyway.
        with torch.no_grad():
            return encoder(obs)
    return encoder(obs)


class QNetwork(nn.Module):
    """DQN network: ``obs -> encoder -> head -> (B, n_actions)`` Q values."""

    def __init__(self, encoder: nn.Module, head: nn.Module) -> None:
        super().__init__()
        _check_compatible("QNetwork", encoder, head)
        self.encoder = encoder
        self.head = head
        self.n_actions: int = head.n_actions

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(obs))


class Actor(nn.Module):
    """Deterministic policy: ``obs -> encoder -> ActorHead -> (B, 3)`` (steer, accel, brake)."""

    def __init__(self, encoder: nn.Module, head: ActorHead) -> None:
        super().__init__()
        _check_compatible("Actor", encoder, head)
        self.encoder = encoder
        self.head = head

    def encode(self, obs: torch.Tensor, detach: bool = False) -> torch.Tensor:
        """Encoder features ``(B, encoder.features)``; without a graph when ``detach``."""
        return _encode(self.encoder, obs, detach)

    def act_from_features(
        self, features: torch.Tensor, detach_features: bool = False
    ) -> torch.Tensor:
        """Actions ``(B, 3)`` from precomputed encoder features."""
        if detach_features:
            features = features.detach()
        return self.head(features)

    def raw_from_features(self, features: torch.Tensor) -> torch.Tensor:
        """The head's pre-squash outputs ``(B, 3)``; ``ActorHead.squash`` turns them into actions."""
        return self.head.raw(features)

    def forward(self, obs: torch.Tensor, detach_features: bool = False) -> torch.Tensor:
        return self.head(self.encode(obs, detach_features))


class Critic(nn.Module):
    """Action-value function: ``obs, action -> encoder + CriticHead -> (B, 1)``."""

    def __init__(self, encoder: nn.Module, head: CriticHead) -> None:
        super().__init__()
        _check_compatible("Critic", encoder, head)
        self.encoder = encoder
        self.head = head

    def encode(self, obs: torch.Tensor, detach: bool = False) -> torch.Tensor:
        """Encoder features ``(B, encoder.features)``; without a graph when ``detach``."""
        return _encode(self.encoder, obs, detach)

    def q_from_features(
        self, features: torch.Tensor, action: torch.Tensor, detach_features: bool = False
    ) -> torch.Tensor:
        """Q ``(B, 1)`` from precomputed encoder features and actions ``(B, action_dim)``."""
        if detach_features:
            features = features.detach()
        return self.head(features, action)

    def forward(
        self, obs: torch.Tensor, action: torch.Tensor, detach_features: bool = False
    ) -> torch.Tensor:
        return self.head(self.encode(obs, detach_features), action)


Features = torch.Tensor | tuple[torch.Tensor, torch.Tensor]


class TwinCritic(nn.Module):
    """Two critics for TD3's clipped double Q: ``forward(obs, action) -> (q1, q2)``, each (B, 1).

    The two critics may share one encoder instance (it then runs once per call) or have
    their own. Their heads are always separate so that the two estimates differ.
    """

    def __init__(self, critic1: Critic, critic2: Critic) -> None:
        super().__init__()
        if critic1 is critic2:
            raise ValueError("TwinCritic needs two distinct critics, got the same one twice")
        if critic1.head is critic2.head:
            raise ValueError("TwinCritic critics must not share a head")
        self.critic1 = critic1
        self.critic2 = critic2

    @classmethod
    def from_factories(
        cls,
        encoder_factory: Callable[[], nn.Module],
        head_factory: Callable[[], CriticHead],
        share_encoder: bool = False,
    ) -> TwinCritic:
        """Build both critics from factories; one encoder for both when ``share_encoder``."""
        encoder1 = encoder_factory()
        encoder2 = encoder1 if share_encoder else encoder_factory()
        return cls(Critic(encoder1, head_factory()), Critic(encoder2, head_factory()))

    @property
    def shares_encoder(self) -> bool:
        return self.critic1.encoder is self.critic2.encoder

    def encode(self, obs: torch.Tensor, detach: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """Features for each critic; the same tensor twice when the encoder is shared."""
        f1 = self.critic1.encode(obs, detach)
        f2 = f1 if self.shares_encoder else self.critic2.encode(obs, detach)
        return f1, f2

    def _split(self, features: Features) -> tuple[torch.Tensor, torch.Tensor]:
        if isinstance(features, torch.Tensor):
            if not self.shares_encoder:
                raise ValueError(
                    "TwinCritic has a separate encoder per critic; pass a (features1, "
                    "features2) pair, e.g. from TwinCritic.encode"
                )
            return features, features
        f1, f2 = features
        return f1, f2

    def q_from_features(
        self, features: Features, action: torch.Tensor, detach_features: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(q1, q2)`` from precomputed features: one tensor if shared, else a pair."""
        f1, f2 = self._split(features)
        return (
            self.critic1.q_from_features(f1, action, detach_features),
            self.critic2.q_from_features(f2, action, detach_features),
        )

    def q1_from_features(
        self, features: Features, action: torch.Tensor, detach_features: bool = False
    ) -> torch.Tensor:
        """First critic's Q ``(B, 1)`` from precomputed features (the TD3 actor loss)."""
        f1, _ = self._split(features)
        return self.critic1.q_from_features(f1, action, detach_features)

    def q1(
        self, obs: torch.Tensor, action: torch.Tensor, detach_features: bool = False
    ) -> torch.Tensor:
        """First critic's Q ``(B, 1)`` alone, as TD3 uses for the actor loss."""
        return self.critic1(obs, action, detach_features)

    def forward(
        self, obs: torch.Tensor, action: torch.Tensor, detach_features: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.q_from_features(self.encode(obs, detach_features), action)


class ActorCritic(nn.Module):
    """An actor and its critic (``Critic`` or ``TwinCritic``), held together.

    ``forward(obs)`` is the policy, ``(B, 3)``. When the actor shares its encoder with the
    critic, ``actor_parameters()`` leaves that encoder out, so an actor optimizer built from
    it never updates the encoder; ``critic_parameters()`` always includes the critic's
    encoder(s). ``copy.deepcopy`` keeps the sharing inside the copy, so target networks made
    that way share their encoder too.
    """

    def __init__(self, actor: Actor, critic: Critic | TwinCritic) -> None:
        super().__init__()
        self.actor = actor
        self.critic = critic

    @property
    def twin(self) -> bool:
        return isinstance(self.critic, TwinCritic)

    def critic_encoders(self) -> list[nn.Module]:
        if isinstance(self.critic, TwinCritic):
            encoders = [self.critic.critic1.encoder, self.critic.critic2.encoder]
            return encoders[:1] if encoders[0] is encoders[1] else encoders
        return [self.critic.encoder]

    @property
    def shares_encoder(self) -> bool:
        """True when the actor's encoder is also (one of) the critic's."""
        return any(self.actor.encoder is e for e in self.critic_encoders())

    def actor_parameters(self) -> list[nn.Parameter]:
        """Actor parameters that the critic does not also own."""
        critic_ids = {id(p) for p in self.critic.parameters()}
        return [p for p in self.actor.parameters() if id(p) not in critic_ids]

    def critic_parameters(self) -> list[nn.Parameter]:
        """All critic parameters, the critic's encoder(s) included."""
        return list(self.critic.parameters())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor(obs)
