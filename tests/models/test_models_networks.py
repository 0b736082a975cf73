"""Composite networks: encoder sharing, detached features, twin critics and trainability."""

from __future__ import annotations

import copy

import pytest
import torch
from pixeldrive.models import (
    Actor,
    ActorCritic,
    ActorHead,
    Critic,
    CriticHead,
    MnihEncoder,
    QHead,
    QNetwork,
    StateEncoder,
    TwinCritic,
    build_actor_critic,
    count_parameters,
)
from torch import nn

STATE_DIM = 29


def _param_ids(module: nn.Module) -> set[int]:
    return {id(p) for p in module.parameters()}


def _grads_absent(module: nn.Module) -> bool:
    return all(p.grad is None or not p.grad.any() for p in module.parameters())


def _grads_present(module: nn.Module) -> bool:
    return any(p.grad is not None and p.grad.any() for p in module.parameters())


def test_shared_encoder_actor_critic_share_parameter_tensors() -> None:
    ac = build_actor_critic((4, 128, 128), share_encoder=True)
    assert ac.actor.encoder is ac.critic.encoder
    assert ac.shares_encoder
    encoder_ids = _param_ids(ac.actor.encoder)
    assert encoder_ids <= _param_ids(ac.critic)
    # One encoder counted once: total = actor + critic - encoder.
    expected = (
        count_parameters(ac.actor)
        + count_parameters(ac.critic)
        - count_parameters(ac.actor.encoder)
    )
    assert count_parameters(ac) == expected
    actor_only = {id(p) for p in ac.actor_parameters()}
    assert actor_only == _param_ids(ac.actor.head)
    assert {id(p) for p in ac.critic_parameters()} == _param_ids(ac.critic)


def test_separate_encoders_share_nothing() -> None:
    ac = build_actor_critic((4, 128, 128), share_encoder=False)
    assert ac.actor.encoder is not ac.critic.encoder
    assert not ac.shares_encoder
    assert not _param_ids(ac.actor) & _param_ids(ac.critic)
    actor_conv = ac.actor.encoder.conv[0].weight
    critic_conv = ac.critic.encoder.conv[0].weight
    assert not torch.equal(actor_conv, critic_conv)
    assert count_parameters(ac) == count_parameters(ac.actor) + count_parameters(ac.critic)
    assert {id(p) for p in ac.actor_parameters()} == _param_ids(ac.actor)


def test_from_features_paths_match_forward(make_frames, make_actions) -> None:
    ac = build_actor_critic((4, 96, 96), share_encoder=True, features=64, hidden=32)
    obs, action = make_frames(6, size=96), make_actions(6)
    features = ac.actor.encode(obs)
    assert features.shape == (6, 64)
    torch.testing.assert_close(ac.actor.act_from_features(features), ac.actor(obs))
    torch.testing.assert_close(ac.critic.q_from_features(features, action), ac.critic(obs, action))
    torch.testing.assert_close(ac(obs), ac.actor(obs))


def test_actor_detach_features_keeps_gradient_out_of_encoder() -> None:
    actor = Actor(StateEncoder(STATE_DIM), ActorHead(600))
    actor(torch.randn(8, STATE_DIM), detach_features=True).sum().backward()
    assert _grads_absent(actor.encoder)
    assert _grads_present(actor.head)

    actor.zero_grad(set_to_none=True)
    actor(torch.randn(8, STATE_DIM)).sum().backward()
    assert _grads_present(actor.encoder)


def test_critic_detach_features_keeps_gradient_out_of_encoder(make_actions) -> None:
    critic = Critic(StateEncoder(STATE_DIM), CriticHead(600))
    obs = torch.randn(8, STATE_DIM)
    critic(obs, make_actions(8), detach_features=True).sum().backward()
    assert _grads_absent(critic.encoder)
    assert _grads_present(critic.head)
    critic.zero_grad(set_to_none=True)
    features = critic.encode(obs)
    critic.q_from_features(features, make_actions(8), detach_features=True).sum().backward()
    assert _grads_absent(critic.encoder)


def test_shared_encoder_recipe_critic_trains_encoder_actor_does_not(
    make_frames, make_actions
) -> None:
    ac = build_actor_critic((4, 64, 64), share_encoder=True, width=0.25, features=32, hidden=16)
    obs, action = make_frames(8, size=64), make_actions(8)
    features = ac.critic.encode(obs)

    critic_loss = (ac.critic.q_from_features(features, action) - 1.0).pow(2).mean()
    critic_loss.backward()
    assert _grads_present(ac.critic.encoder)
    ac.zero_grad(set_to_none=True)

    policy_action = ac.actor.act_from_features(features, detach_features=True)
    actor_loss = -ac.critic.q_from_features(features, policy_action, detach_features=True).mean()
    actor_loss.backward()
    assert _grads_absent(ac.actor.encoder)
    assert _grads_present(ac.actor.head)


@pytest.mark.parametrize("share", [False, True])
def test_twin_critic_two_different_estimates(share: bool, make_actions) -> None:
    twin = TwinCritic.from_factories(
        lambda: StateEncoder(STATE_DIM), lambda: CriticHead(600), share_encoder=share
    )
    assert twin.shares_encoder is share
    assert (twin.critic1.encoder is twin.critic2.encoder) is share
    assert twin.critic1.head is not twin.critic2.head
    obs, action = torch.randn(32, STATE_DIM), make_actions(32)
    q1, q2 = twin(obs, action)
    assert q1.shape == (32, 1) and q2.shape == (32, 1)
    assert not torch.allclose(q1, q2)
    torch.testing.assert_close(twin.q1(obs, action), q1)
    torch.testing.assert_close(twin.critic2(obs, action), q2)
    features = twin.encode(obs)
    torch.testing.assert_close(twin.q_from_features(features, action)[1], q2)
    torch.testing.assert_close(twin.q1_from_features(features, action), q1)


def test_twin_critic_single_feature_tensor_only_when_shared(make_actions) -> None:
    separate = TwinCritic(
        Critic(StateEncoder(STATE_DIM), CriticHead(600)),
        Critic(StateEncoder(STATE_DIM), CriticHead(600)),
    )
    features = separate.critic1.encode(torch.randn(4, STATE_DIM))
    with pytest.raises(ValueError, match="pair"):
        separate.q_from_features(features, make_actions(4))
    encoder = StateEncoder(STATE_DIM)
    shared = TwinCritic(Critic(encoder, CriticHead(600)), Critic(encoder, CriticHead(600)))
    q1, q2 = shared.q_from_features(encoder(torch.randn(4, STATE_DIM)), make_actions(4))
    assert q1.shape == q2.shape == (4, 1)


def test_twin_critic_rejects_one_critic_twice() -> None:
    critic = Critic(StateEncoder(STATE_DIM), CriticHead(600))
    with pytest.raises(ValueError, match="distinct"):
        TwinCritic(critic, critic)
    head = CriticHead(600)
    with pytest.raises(ValueError, match="head"):
        TwinCritic(Critic(StateEncoder(STATE_DIM), head), Critic(StateEncoder(STATE_DIM), head))


def test_twin_critic_detach_features(make_actions) -> None:
    twin = TwinCritic.from_factories(lambda: StateEncoder(STATE_DIM), lambda: CriticHead(600))
    q1, q2 = twin(torch.randn(8, STATE_DIM), make_actions(8), detach_features=True)
    (q1 + q2).sum().backward()
    assert _grads_absent(twin.critic1.encoder) and _grads_absent(twin.critic2.encoder)
    assert _grads_present(twin.critic1.head) and _grads_present(twin.critic2.head)


def test_actor_critic_with_shared_twin_excludes_encoder_from_actor_parameters() -> None:
    ac = build_actor_critic((STATE_DIM,), share_encoder=True, twin=True)
    assert ac.twin and ac.shares_encoder
    assert ac.critic.critic1.encoder is ac.actor.encoder is ac.critic.critic2.encoder
    assert {id(p) for p in ac.actor_parameters()} == _param_ids(ac.actor.head)


def test_deepcopy_keeps_encoder_sharing() -> None:
    ac = build_actor_critic((STATE_DIM,), share_encoder=True)
    target = copy.deepcopy(ac)
    assert target.actor.encoder is target.critic.encoder
    assert target.actor.encoder is not ac.actor.encoder


def test_mismatched_encoder_and_head_raise() -> None:
    with pytest.raises(ValueError, match="512 features"):
        QNetwork(MnihEncoder(input_size=84), QHead(256, 10))
    with pytest.raises(ValueError, match="features"):
        Actor(nn.Linear(4, 4), ActorHead(4))
    with pytest.raises(ValueError, match="600 features"):
        Critic(StateEncoder(STATE_DIM), CriticHead(300))


def _fit(module: nn.Module, loss_fn, steps: int = 30, lr: float = 1e-3) -> tuple[float, float]:
    optimizer = torch.optim.Adam(module.parameters(), lr=lr)
    first = loss_fn().item()
    for _ in range(steps):
        optimizer.zero_grad()
        loss = loss_fn()
        loss.backward()
        optimizer.step()
    return first, loss_fn().item()


def test_q_network_is_trainable(make_frames) -> None:
    net = QNetwork(MnihEncoder(input_size=64, width=0.25, features=32), QHead(32, 9))
    obs = make_frames(16, size=64)
    target = torch.randn(16, 9)
    first, last = _fit(net, lambda: (net(obs) - target).pow(2).mean())
    assert last < 0.7 * first


def test_actor_is_trainable() -> None:
    actor = Actor(StateEncoder(STATE_DIM, hidden=(32, 32)), ActorHead(32, hidden=32))
    obs = torch.randn(16, STATE_DIM)
    target = torch.tensor([[-0.8, 0.9, 0.1]]).expand(16, 3)
    first, last = _fit(actor, lambda: (actor(obs) - target).pow(2).mean(), steps=50, lr=1e-2)
    assert last < 0.5 * first


def test_critic_is_trainable(make_actions) -> None:
    critic = Critic(StateEncoder(STATE_DIM, hidden=(32, 32)), CriticHead(32, hidden=32))
    obs, action = torch.randn(16, STATE_DIM), make_actions(16)
    target = torch.randn(16, 1) + 2.0
    first, last = _fit(critic, lambda: (critic(obs, action) - target).pow(2).mean(), lr=1e-2)
    assert last < 0.5 * first


def test_actor_critic_container_holds_both() -> None:
    actor = Actor(StateEncoder(STATE_DIM), ActorHead(600))
    critic = Critic(StateEncoder(STATE_DIM), CriticHead(600))
    ac = ActorCritic(actor, critic)
    assert not ac.twin and not ac.shares_encoder
    assert ac.critic_encoders() == [critic.encoder]
    assert ac(torch.randn(3, STATE_DIM)).shape == (3, 3)
