"""Builders: encoder choice, output shapes, shape errors, parameter counts, safetensors I/O."""

from __future__ import annotations

import pytest
import torch
from pixeldrive.models import (
    DuelingQHead,
    MnihEncoder,
    QHead,
    StateEncoder,
    TwinCritic,
    build_actor_critic,
    build_encoder,
    build_q_network,
    count_parameters,
)
from safetensors.torch import load_file, load_model, save_file, save_model
from torch import nn

OBS = (4, 128, 128)

# Default pixel encoder at 128x128: three convs (weights + biases) and the 6400 -> 512 layer.
ENCODER_PARAMS = (
    (4 * 32 * 16 * 16 + 32) + (32 * 64 * 7 * 7 + 64) + (64 * 64 * 3 * 3 + 64) + (6400 * 512 + 512)
)
ACTOR_HEAD_PARAMS = (512 * 600 + 600) + (600 * 3 + 3)
CRITIC_HEAD_PARAMS = (515 * 600 + 600) + (600 + 1)


def test_build_encoder_picks_by_shape() -> None:
    assert isinstance(build_encoder(OBS), MnihEncoder)
    assert isinstance(build_encoder((29,)), StateEncoder)
    assert isinstance(build_encoder(29), StateEncoder)
    enc = build_encoder((3, 84, 84), width=0.5, features=128)
    assert (enc.in_channels, enc.input_size, enc.features) == (3, 84, 128)
    assert build_encoder((29,), state_hidden=(64, 32)).features == 32


@pytest.mark.parametrize("batch", [1, 32])
@pytest.mark.parametrize("dueling", [False, True])
def test_build_q_network_shapes(batch: int, dueling: bool, make_frames) -> None:
    net = build_q_network(OBS, 1053, dueling=dueling)
    assert isinstance(net.head, DuelingQHead if dueling else QHead)
    assert net.n_actions == 1053
    q = net(make_frames(batch))
    assert q.shape == (batch, 1053)
    assert torch.isfinite(q).all()


def test_build_q_network_state_and_options() -> None:
    net = build_q_network((29,), 27, dueling=True, hidden=64)
    assert net(torch.randn(5, 29)).shape == (5, 27)
    assert net.head.hidden == 64
    slim = build_q_network(OBS, 1053, dueling=False, width=0.5, features=256)
    assert slim.encoder.features == 256 and slim.head.in_features == 256


def test_default_q_network_parameter_count() -> None:
    net = build_q_network(OBS, 1053, dueling=False)
    assert count_parameters(net.encoder) == ENCODER_PARAMS == 3_447_456
    assert count_parameters(net) == ENCODER_PARAMS + 512 * 1053 + 1053 == 3_987_645
    dueling = build_q_network(OBS, 1053, dueling=True)
    streams = (512 * 512 + 512 + 512 + 1) + (512 * 512 + 512 + 512 * 1053 + 1053)
    assert count_parameters(dueling) == ENCODER_PARAMS + streams


def test_default_actor_critic_parameter_counts() -> None:
    separate = build_actor_critic(OBS)
    assert count_parameters(separate.actor) == ENCODER_PARAMS + ACTOR_HEAD_PARAMS == 3_757_059
    assert count_parameters(separate.critic) == ENCODER_PARAMS + CRITIC_HEAD_PARAMS == 3_757_657
    shared = build_actor_critic(OBS, share_encoder=True)
    assert count_parameters(shared) == ENCODER_PARAMS + ACTOR_HEAD_PARAMS + CRITIC_HEAD_PARAMS


def test_count_parameters_trainable_only() -> None:
    net = build_q_network((29,), 5, dueling=False)
    total = count_parameters(net)
    for p in net.encoder.parameters():
        p.requires_grad_(False)
    assert count_parameters(net, trainable_only=True) == total - count_parameters(net.encoder)
    assert count_parameters(net) == total


@pytest.mark.parametrize("share", [False, True])
@pytest.mark.parametrize("twin", [False, True])
@pytest.mark.parametrize("batch_norm", [False, True])
def test_build_actor_critic_pixel_shapes(
    share: bool, twin: bool, batch_norm: bool, make_frames, make_actions
) -> None:
    ac = build_actor_critic(OBS, share_encoder=share, batch_norm=batch_norm, twin=twin)
    assert ac.shares_encoder is share and ac.twin is twin
    assert isinstance(ac.critic, TwinCritic) is twin
    for batch, train in ((32, True), (1, False)):
        ac.train(train)
        obs, action = make_frames(batch), make_actions(batch)
        assert ac.actor(obs).shape == (batch, 3)
        q = ac.critic(obs, action)
        for value in q if twin else (q,):
            assert value.shape == (batch, 1)


def test_build_actor_critic_state_vector() -> None:
    ac = build_actor_critic(29, twin=True, batch_norm=True)
    assert isinstance(ac.actor.encoder, StateEncoder) and ac.actor.encoder.features == 600
    assert not ac.critic.shares_encoder
    ac.eval()
    q1, q2 = ac.critic(torch.randn(1, 29), ac.actor(torch.randn(1, 29)))
    assert q1.shape == q2.shape == (1, 1)


def test_build_actor_critic_twin_share_encoder_only_between_critics() -> None:
    ac = build_actor_critic((29,), twin=True, twin_share_encoder=True)
    assert ac.critic.shares_encoder
    assert not ac.shares_encoder


def test_build_actor_critic_batch_norm_in_both_heads() -> None:
    ac = build_actor_critic((29,), batch_norm=True)
    for head in (ac.actor.head, ac.critic.head):
        assert any(isinstance(m, nn.BatchNorm1d) for m in head.modules())
    plain = build_actor_critic((29,), batch_norm=False)
    assert not any(isinstance(m, nn.BatchNorm1d) for m in plain.modules())


@pytest.mark.parametrize(
    ("shape", "pattern"),
    [
        ((4, 128, 96), "H != W"),
        ((4, 32, 32), "too small"),
        ((4, 128), "2 dims"),
        ((1, 4, 128, 128), "4 dims"),
        ((), "0 dims"),
        ((0,), "positive"),
        ((4, 128.0, 128), "ints"),
        (None, "obs_shape"),
    ],
)
def test_builders_reject_bad_obs_shapes(shape, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        build_q_network(shape, 1053, dueling=False)
    with pytest.raises(ValueError, match=pattern):
        build_actor_critic(shape)


def test_builders_reject_bad_action_sizes() -> None:
    with pytest.raises(ValueError, match="n_actions"):
        build_q_network(OBS, 0, dueling=False)
    with pytest.raises(ValueError, match="steer, accel, brake"):
        build_actor_critic(OBS, action_dim=2)


def test_q_network_safetensors_round_trip(tmp_path, make_frames) -> None:
    net = build_q_network(OBS, 1053, dueling=True)
    obs = make_frames(4)
    path = tmp_path / "q.safetensors"
    save_file(net.state_dict(), str(path))
    fresh = build_q_network(OBS, 1053, dueling=True)
    assert not torch.allclose(fresh(obs), net(obs))
    fresh.load_state_dict(load_file(str(path)))
    torch.testing.assert_close(fresh(obs), net(obs), rtol=0, atol=0)


def test_actor_critic_safetensors_round_trip_with_batch_norm_stats(
    tmp_path, make_frames, make_actions
) -> None:
    kwargs = {"share_encoder": False, "batch_norm": True, "twin": True, "width": 0.5}
    ac = build_actor_critic(OBS, **kwargs)
    ac.train()
    obs, action = make_frames(8), make_actions(8)
    ac.actor(obs)
    ac.critic(obs, action)  # updates the batch norm running statistics
    ac.eval()
    path = tmp_path / "ac.safetensors"
    save_file(ac.state_dict(), str(path))
    fresh = build_actor_critic(OBS, **kwargs).eval()
    fresh.load_state_dict(load_file(str(path)))
    torch.testing.assert_close(fresh.actor(obs), ac.actor(obs), rtol=0, atol=0)
    for got, want in zip(fresh.critic(obs, action), ac.critic(obs, action), strict=True):
        torch.testing.assert_close(got, want, rtol=0, atol=0)


def test_shared_encoder_round_trip_with_save_model(tmp_path, make_frames, make_actions) -> None:
    ac = build_actor_critic((4, 84, 84), share_encoder=True, twin=True, features=64)
    obs, action = make_frames(3, size=84), make_actions(3)
    path = tmp_path / "shared.safetensors"
    save_model(ac, str(path))
    fresh = build_actor_critic((4, 84, 84), share_encoder=True, twin=True, features=64)
    load_model(fresh, str(path))
    assert fresh.actor.encoder is fresh.critic.critic1.encoder is fresh.critic.critic2.encoder
    torch.testing.assert_close(fresh.actor(obs), ac.actor(obs), rtol=0, atol=0)
    torch.testing.assert_close(fresh.critic.q1(obs, action), ac.critic.q1(obs, action))
