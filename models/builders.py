"""Builders that pick an encoder from the observation shape and assemble whole networks.

A ``(C, H, W)`` shape (square frames, e.g. ``(4, 128, 128)``) gets a ``MnihEncoder``;
a ``(D,)`` shape or a plain int ``D`` gets a ``StateEncoder``. ``width`` and ``features``
size the pixel encoder; ``state_hidden`` sizes the state encoder.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from torch import nn

from .encoders import MnihEncoder, StateEncoder, mnih_min_input_size
from .heads import ACTION_DIM, ActorHead, BoxActorHead, CriticHead, DuelingQHead, QHead
from .networks import Actor, ActorCritic, Critic, QNetwork, TwinCritic

ObsShape = int | Sequence[int]


def _normalize_shape(obs_shape: ObsShape) -> tuple[int, ...]:
    if isinstance(obs_shape, int):
        obs_shape = (obs_shape,)
    try:
        shape = tuple(obs_shape)
    except TypeError:
        raise ValueError(
            f"obs_shape must be (C, H, W), (D,) or an int D, got {obs_shape!r}"
        ) from None
    # bool is an int subclass but never a meaningful dimension.
    if not all(isinstance(d, int) and not isinstance(d, bool) for d in shape):
        raise ValueError(f"obs_shape must contain ints, got {shape!r}")
    if len(shape) not in (1, 3):
        raise ValueError(
            f"obs_shape must be (C, H, W) for frames or (D,) for a state vector, "
            f"got {shape} with {len(shape)} dims"
        )
    if min(shape) < 1:
        raise ValueError(f"obs_shape dims must be positive, got {shape}")
    if len(shape) == 3:
        _, height, width = shape
        if height != width:
            raise ValueError(
                f"obs_shape {shape} has H != W ({height} != {width}); MnihEncoder needs "
                f"square frames"
            )
        min_size = mnih_min_input_size()
        if height < min_size:
            raise ValueError(
                f"obs_shape {shape} is too small: MnihEncoder needs H = W >= {min_size}"
            )
    return shape


def encoder_factory(
    obs_shape: ObsShape,
    width: float = 1.0,
    features: int = 512,
    state_hidden: Sequence[int] = (300, 600),
    precision: str = "fp32",
) -> Callable[[], nn.Module]:
    """A zero-argument callable that builds a fresh encoder for ``obs_shape`` on each call.

    The shape is checked here, once, so a bad shape fails before any network is built.
    ``precision`` ("fp32" or "bf16") applies to the pixel encoder.
    """
    shape = _normalize_shape(obs_shape)
    if len(shape) == 3:
        channels, size, _ = shape
        return lambda: MnihEncoder(channels, size, width=width, features=features,
                                   precision=precision)
    hidden = tuple(state_hidden)
    return lambda: StateEncoder(shape[0], hidden)


def build_encoder(
    obs_shape: ObsShape,
    width: float = 1.0,
    features: int = 512,
    state_hidden: Sequence[int] = (300, 600),
    precision: str = "fp32",
) -> nn.Module:
    """``MnihEncoder`` for ``(C, H, W)``, ``StateEncoder`` for ``(D,)``; output ``(B, .features)``."""
    return encoder_factory(obs_shape, width, features, state_hidden, precision)()


def build_q_network(
    obs_shape: ObsShape,
    n_actions: int = 1053,
    dueling: bool = False,
    width: float = 1.0,
    features: int = 512,
    hidden: int | None = None,
    state_hidden: Sequence[int] = (300, 600),
    precision: str = "fp32",
) -> QNetwork:
    """DQN network ``obs -> (B, n_actions)``.

    ``hidden`` is the head's hidden layer: None for a plain linear ``QHead``; for the
    dueling head, None means the default of 512 units per stream.
    """
    if n_actions < 1:
        raise ValueError(f"n_actions must be at least 1, got {n_actions}")
    encoder = build_encoder(obs_shape, width, features, state_hidden, precision)
    if dueling:
        head: nn.Module = DuelingQHead(
            encoder.features, n_actions, hidden=512 if hidden is None else hidden
        )
    else:
        head = QHead(encoder.features, n_actions, hidden=hidden)
    return QNetwork(encoder, head)


def build_actor_critic(
    obs_shape: ObsShape,
    action_dim: int = ACTION_DIM,
    share_encoder: bool = False,
    batch_norm: bool = False,
    twin: bool = False,
    width: float = 1.0,
    features: int = 512,
    hidden: int | None = 600,
    state_hidden: Sequence[int] = (300, 600),
    twin_share_encoder: bool = False,
    critic_hidden: int | None | str = "same",
    critic_batch_norm: bool | None = None,
    precision: str = "fp32",
    brake_releases_throttle: bool = False,
    action_bounds: tuple[Sequence[float], Sequence[float]] | None = None,
    critic_state_hidden: Sequence[int] | None = None,
) -> ActorCritic:
    """Actor and critic (a ``TwinCritic`` when ``twin``) for DDPG/TD3.

    ``share_encoder``: one encoder for the actor and every critic. Otherwise the actor
    has its own encoder, and the twin critics have one each, or one between them when
    ``twin_share_encoder``. ``hidden`` is the hidden width of the actor head (and of the
    critic head unless ``critic_hidden`` is given); ``batch_norm`` adds BatchNorm1d before
    the last layer of the actor head (and of the critic head unless ``critic_batch_norm``
    is given). ``brake_releases_throttle`` goes to the actor head. The critic returns
    ``(B, 1)``.

    ``action_bounds`` ``(low, high)``: actions in any box (a ``BoxActorHead``, ``action_dim``
    taken from it) instead of the car's controls. ``critic_state_hidden``: the critic's own
    state-trunk sizes (a state observation; the critics then never share the actor's trunk).
    """
    if action_bounds is not None:
        action_dim = len(action_bounds[0])
    elif action_dim != ACTION_DIM:
        raise ValueError(
            f"action_dim must be {ACTION_DIM}: the actor emits (steer, accel, brake), "
            f"got {action_dim}; give action_bounds for another box of actions"
        )
    make_encoder = encoder_factory(obs_shape, width, features, state_hidden, precision)
    make_critic_encoder = make_encoder
    if critic_state_hidden is not None:
        if share_encoder:
            raise ValueError("critic_state_hidden gives the critic its own trunk; it cannot "
                             "also share the actor's (share_encoder)")
        make_critic_encoder = encoder_factory(obs_shape, width, features, critic_state_hidden,
                                              precision)
    actor_encoder = make_encoder()
    n_features = actor_encoder.features
    c_hidden = hidden if critic_hidden == "same" else critic_hidden
    c_bn = batch_norm if critic_batch_norm is None else critic_batch_norm

    def critic_encoder() -> nn.Module:
        return actor_encoder if share_encoder else make_critic_encoder()

    c_features = n_features if critic_state_hidden is None else make_critic_encoder().features

    def critic_head() -> CriticHead:
        return CriticHead(c_features, action_dim, hidden=c_hidden, batch_norm=c_bn)

    head: nn.Module
    if action_bounds is not None:
        head = BoxActorHead(n_features, action_bounds[0], action_bounds[1], hidden=hidden,
                            batch_norm=batch_norm)
    else:
        head = ActorHead(n_features, hidden=hidden, batch_norm=batch_norm,
                         brake_releases_throttle=brake_releases_throttle)
    actor = Actor(actor_encoder, head)
    critic: Critic | TwinCritic
    if twin:
        encoder1 = critic_encoder()
        encoder2 = encoder1 if (share_encoder or twin_share_encoder) else critic_encoder()
        critic = TwinCritic(Critic(encoder1, critic_head()), Critic(encoder2, critic_head()))
    else:
        critic = Critic(critic_encoder(), critic_head())
    return ActorCritic(actor, critic)
