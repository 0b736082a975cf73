"""Torch networks for the pixeldrive agent: pixel/state encoders, Q and actor-critic heads.

Observations are ``(B, 4, 128, 128)`` uint8 frame stacks (the encoder divides by 255) or
``(B, D)`` state vectors. Q networks return ``(B, n_actions)``; actors return ``(B, 3)``
(steer in [-1, 1], accel and brake in [0, 1]); critics return ``(B, 1)``.
"""

from .builders import build_actor_critic, build_encoder, build_q_network, encoder_factory
from .encoders import MnihEncoder, StateEncoder, conv_output_size, mnih_min_input_size
from .heads import ACTION_DIM, ActorHead, BoxActorHead, CriticHead, DuelingQHead, QHead
from .networks import Actor, ActorCritic, Critic, QNetwork, TwinCritic
from .utils import count_parameters

__all__ = [
    "ACTION_DIM",
    "Actor",
    "ActorCritic",
    "ActorHead",
    "BoxActorHead",
    "Critic",
    "CriticHead",
    "DuelingQHead",
    "MnihEncoder",
    "QHead",
    "QNetwork",
    "StateEncoder",
    "TwinCritic",
    "build_actor_critic",
    "build_encoder",
    "build_q_network",
    "conv_output_size",
    "count_parameters",
    "encoder_factory",
    "mnih_min_input_size",
]
