"""Q, dueling, actor and critic heads on precomputed features."""

from __future__ import annotations

import pytest
import torch
from pixeldrive.models import ActorHead, CriticHead, DuelingQHead, QHead
from pixeldrive.models.heads import limit_throttle, release_throttle
from torch import nn

FEATURES = 64


@pytest.mark.parametrize("batch", [1, 32])
@pytest.mark.parametrize("hidden", [None, 128])
def test_q_head_shapes(batch: int, hidden: int | None) -> None:
    head = QHead(FEATURES, 1053, hidden=hidden)
    assert head(torch.randn(batch, FEATURES)).shape == (batch, 1053)
    linears = [m for m in head.modules() if isinstance(m, nn.Linear)]
    expected = [(FEATURES, 1053)] if hidden is None else [(FEATURES, 128), (128, 1053)]
    assert [(fc.in_features, fc.out_features) for fc in linears] == expected


def test_q_head_defaults_to_1053_actions() -> None:
    assert QHead(FEATURES).n_actions == 1053
    assert QHead(FEATURES)(torch.randn(2, FEATURES)).shape == (2, 1053)


def test_q_head_wrong_feature_shape_raises() -> None:
    with pytest.raises(ValueError, match=r"\(B, 64\).*\(2, 63\)"):
        QHead(FEATURES, 5)(torch.randn(2, 63))


@pytest.mark.parametrize("batch", [1, 32])
@pytest.mark.parametrize("hidden", [512, None])
def test_dueling_mean_advantage_is_zero(batch: int, hidden: int | None) -> None:
    head = DuelingQHead(FEATURES, 1053, hidden=hidden)
    features = torch.randn(batch, FEATURES) * 3
    q = head(features)
    value, advantage = head.streams(features)
    assert q.shape == (batch, 1053)
    assert value.shape == (batch, 1) and advantage.shape == (batch, 1053)
    torch.testing.assert_close((q - value).mean(dim=1), torch.zeros(batch), atol=1e-5, rtol=0)
    torch.testing.assert_close(q, value + advantage - advantage.mean(dim=1, keepdim=True))
    # The advantage stream is not trivially constant, so Q varies across actions.
    assert (q.std(dim=1) > 0).all()


def test_dueling_value_shifts_all_actions_equally() -> None:
    head = DuelingQHead(FEATURES, 7, hidden=16)
    features = torch.randn(4, FEATURES)
    before = head(features)
    with torch.no_grad():
        head.value[-1].bias += 10.0
    torch.testing.assert_close(head(features) - before, torch.full((4, 7), 10.0))


@pytest.mark.parametrize("batch", [1, 32])
@pytest.mark.parametrize("hidden", [600, None])
def test_actor_head_shape_and_initial_middle(batch: int, hidden: int | None) -> None:
    head = ActorHead(FEATURES, hidden=hidden)
    actions = head(torch.randn(batch, FEATURES))
    assert actions.shape == (batch, 3)
    assert head.out.weight.abs().max() <= 3e-3
    # a fresh actor drives gently forward: steer 0, accel 0.7, brake 0.05
    start = torch.tensor([0.0, 0.7, 0.05]).expand(batch, 3)
    torch.testing.assert_close(actions, start, atol=0.1, rtol=0)
    centred = ActorHead(FEATURES, hidden=hidden, initial_action=(0.0, 0.5, 0.5))
    torch.testing.assert_close(centred(torch.randn(batch, FEATURES)),
                               torch.tensor([0.0, 0.5, 0.5]).expand(batch, 3), atol=0.1, rtol=0)
    with pytest.raises(ValueError, match="initial_action"):
        ActorHead(FEATURES, hidden=hidden, initial_action=(0.0, 1.0, 0.0))


@pytest.mark.parametrize("scale", [1e3, 1e6, 1e12, -1e12])
def test_actor_head_respects_ranges_for_huge_inputs(scale: float) -> None:
    head = ActorHead(FEATURES, hidden=32)
    with torch.no_grad():
        head.out.weight.normal_(0.0, 10.0)
    actions = head(torch.randn(256, FEATURES) * scale)
    assert torch.isfinite(actions).all()
    steer, pedals = actions[:, 0], actions[:, 1:]
    assert steer.min() >= -1 and steer.max() <= 1
    assert pedals.min() >= 0 and pedals.max() <= 1


def test_actor_squash_uses_tanh_for_steer_and_sigmoid_for_pedals() -> None:
    raw = torch.tensor([[-100.0, -100.0, -100.0], [0.0, 0.0, 0.0], [100.0, 100.0, 100.0]])
    expected = torch.tensor([[-1.0, 0.0, 0.0], [0.0, 0.5, 0.5], [1.0, 1.0, 1.0]])
    torch.testing.assert_close(ActorHead(FEATURES).squash(raw), expected)
    raw = torch.tensor([[0.3, -0.7, 1.2]])
    expected = torch.tensor([[torch.tanh(torch.tensor(0.3)), 0.0, 0.0]])
    expected[0, 1:] = torch.sigmoid(torch.tensor([-0.7, 1.2]))
    torch.testing.assert_close(ActorHead(FEATURES).squash(raw), expected)


def test_release_throttle_scales_and_limit_throttle_caps() -> None:
    a = torch.tensor([[0.3, 1.0, 0.0], [-0.2, 0.8, 0.5], [0.0, 0.6, 1.0]])
    released = release_throttle(a)
    torch.testing.assert_close(released, torch.tensor([[0.3, 1.0, 0.0], [-0.2, 0.4, 0.5],
                                                       [0.0, 0.0, 1.0]]))
    torch.testing.assert_close(limit_throttle(a), torch.tensor([[0.3, 1.0, 0.0], [-0.2, 0.5, 0.5],
                                                                [0.0, 0.0, 1.0]]))
    torch.testing.assert_close(limit_throttle(released), released)  # a no-op inside the set


def test_an_actor_whose_brake_releases_the_throttle_never_presses_both() -> None:
    head = ActorHead(FEATURES, hidden=32, brake_releases_throttle=True)
    with torch.no_grad():
        head.out.weight.normal_(0.0, 1.0)
    actions = head(torch.randn(512, FEATURES))
    accel, brake = actions[:, 1], actions[:, 2]
    assert (accel <= 1 - brake + 1e-6).all()
    assert brake.max() > 0.5 and accel.max() > 0.5  # both pedals still reach far
    # more brake takes throttle off: the brake's raw output has a negative gradient on accel
    raw = torch.zeros(1, 3, requires_grad=True)
    head.squash(raw)[0, 1].backward()
    assert raw.grad[0, 2] < 0 and raw.grad[0, 1] > 0
    plain = ActorHead(FEATURES, hidden=32)
    raw = torch.zeros(1, 3, requires_grad=True)
    plain.squash(raw)[0, 1].backward()
    assert raw.grad[0, 2] == 0


@pytest.mark.parametrize("hidden", [600, None])
def test_actor_head_batch_norm_train_and_eval(hidden: int | None) -> None:
    head = ActorHead(FEATURES, hidden=hidden, batch_norm=True)
    norms = [m for m in head.body if isinstance(m, nn.BatchNorm1d)]
    assert len(norms) == 1 and norms[0].num_features == (hidden or FEATURES)
    # Batch norm sits right before the output layer (ReLU in between when hidden).
    assert isinstance(head.body[-2 if hidden else -1], nn.BatchNorm1d)

    head.train()
    features = torch.randn(32, FEATURES) * 4 + 2
    assert head(features).shape == (32, 3)
    assert not torch.allclose(norms[0].running_mean, torch.zeros_like(norms[0].running_mean))
    with pytest.raises(ValueError, match=r"eval\(\)"):
        head(features[:1])

    head.eval()
    single = head(features[:1])
    assert single.shape == (1, 3)
    # In eval mode each sample is normalised with the running stats, independent of the batch.
    torch.testing.assert_close(single, head(features)[:1])


@pytest.mark.parametrize("batch", [1, 32])
@pytest.mark.parametrize("hidden", [600, None])
def test_critic_head_one_scalar_per_sample(batch: int, hidden: int | None, make_actions) -> None:
    head = CriticHead(FEATURES, 3, hidden=hidden)
    q = head(torch.randn(batch, FEATURES), make_actions(batch))
    assert q.shape == (batch, 1)
    first = [m for m in head.modules() if isinstance(m, nn.Linear)][0]
    assert first.in_features == FEATURES + 3
    assert head.out.out_features == 1


def test_critic_head_depends_on_the_action(make_actions) -> None:
    head = CriticHead(FEATURES)
    features = torch.randn(8, FEATURES)
    assert not torch.allclose(head(features, make_actions(8)), head(features, make_actions(8)))


def test_critic_head_rejects_bad_actions(make_actions) -> None:
    head = CriticHead(FEATURES)
    with pytest.raises(ValueError, match=r"\(B, 3\).*\(4, 2\)"):
        head(torch.randn(4, FEATURES), torch.zeros(4, 2))
    with pytest.raises(ValueError, match="batch size"):
        head(torch.randn(4, FEATURES), make_actions(5))
    with pytest.raises(ValueError, match=r"\(B, 64\)"):
        head(torch.randn(4, FEATURES + 1), make_actions(4))


def test_critic_head_batch_norm_train_and_eval(make_actions) -> None:
    head = CriticHead(FEATURES, batch_norm=True)
    assert isinstance(head.body[-2], nn.BatchNorm1d) and head.body[-2].num_features == 600
    head.train()
    assert head(torch.randn(32, FEATURES), make_actions(32)).shape == (32, 1)
    with pytest.raises(ValueError, match="batch of at least 2"):
        head(torch.randn(1, FEATURES), make_actions(1))
    head.eval()
    assert head(torch.randn(1, FEATURES), make_actions(1)).shape == (1, 1)


@pytest.mark.parametrize(
    "build",
    [
        lambda: QHead(0, 5),
        lambda: QHead(8, 0),
        lambda: DuelingQHead(8, 5, hidden=0),
        lambda: ActorHead(0),
        lambda: CriticHead(8, action_dim=0),
    ],
)
def test_heads_reject_bad_sizes(build) -> None:
    with pytest.raises(ValueError):
        build()
