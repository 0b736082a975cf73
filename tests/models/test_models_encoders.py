"""MnihEncoder and StateEncoder: layer sizes, shapes, input scaling and shape errors."""

from __future__ import annotations

import re

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from pixeldrive.models import MnihEncoder, StateEncoder, conv_output_size, mnih_min_input_size
from torch import nn


def _convs(encoder: MnihEncoder) -> list[nn.Conv2d]:
    return [m for m in encoder.modules() if isinstance(m, nn.Conv2d)]


def test_mnih_layer_sizes_at_128() -> None:
    enc = MnihEncoder()
    convs = _convs(enc)
    spec = [(c.in_channels, c.out_channels, c.kernel_size, c.stride, c.padding) for c in convs]
    assert spec == [
        (4, 32, (16, 16), (4, 4), (0, 0)),
        (32, 64, (7, 7), (2, 2), (0, 0)),
        (64, 64, (3, 3), (1, 1), (0, 0)),
    ]
    # 128 -> (128-16)/4+1 = 29 -> (29-7)/2+1 = 12 -> 12-3+1 = 10
    assert enc.conv_output_shape == (64, 10, 10)
    assert enc.flatten_size == 6400
    linears = [m for m in enc.modules() if isinstance(m, nn.Linear)]
    assert [(fc.in_features, fc.out_features) for fc in linears] == [(6400, 512)]
    assert enc.features == 512 and enc.in_channels == 4 and enc.input_size == 128
    conv_out = enc.conv(torch.zeros(2, 4, 128, 128))
    assert conv_out.shape == (2, 64, 10, 10)


def test_mnih_has_relu_after_every_layer() -> None:
    enc = MnihEncoder()
    kinds = [type(m) for m in enc.modules() if isinstance(m, nn.Conv2d | nn.Linear | nn.ReLU)]
    assert kinds == [nn.Conv2d, nn.ReLU, nn.Conv2d, nn.ReLU, nn.Conv2d, nn.ReLU, nn.Linear, nn.ReLU]
    out = enc(torch.randint(0, 256, (4, 4, 128, 128), dtype=torch.uint8))
    assert (out >= 0).all()


@pytest.mark.parametrize("batch", [1, 32])
def test_mnih_output_shape(batch: int, make_frames) -> None:
    enc = MnihEncoder()
    out = enc(make_frames(batch))
    assert out.shape == (batch, 512)
    assert out.dtype == torch.float32


@pytest.mark.parametrize(("size", "flat"), [(84, 64 * 4 * 4), (96, 64 * 6 * 6), (56, 64)])
def test_mnih_other_input_sizes(size: int, flat: int, make_frames) -> None:
    enc = MnihEncoder(input_size=size, features=32)
    assert enc.flatten_size == flat
    assert enc(make_frames(3, size=size)).shape == (3, 32)


@settings(max_examples=20, deadline=None)
@given(size=st.integers(min_value=56, max_value=140), channels=st.integers(1, 6))
def test_mnih_flatten_size_matches_real_conv_output(size: int, channels: int) -> None:
    enc = MnihEncoder(in_channels=channels, input_size=size, features=8)
    conv_out = enc.conv(torch.zeros(1, channels, size, size))
    assert conv_out[0].numel() == enc.flatten_size
    assert tuple(conv_out.shape[1:]) == enc.conv_output_shape


def test_mnih_min_input_size_is_the_receptive_field() -> None:
    assert mnih_min_input_size() == 56
    assert conv_output_size(56, 16, 4) == 11
    MnihEncoder(input_size=56)
    with pytest.raises(ValueError, match="input_size=55"):
        MnihEncoder(input_size=55)
    with pytest.raises(ValueError, match="input_size"):
        MnihEncoder(input_size=32)


def test_mnih_width_scales_channels() -> None:
    enc = MnihEncoder(width=0.5, features=256)
    assert [c.out_channels for c in _convs(enc)] == [16, 32, 32]
    assert enc.flatten_size == 32 * 10 * 10
    assert enc(torch.zeros(2, 4, 128, 128, dtype=torch.uint8)).shape == (2, 256)
    wide = MnihEncoder(width=2.0)
    assert [c.out_channels for c in _convs(wide)] == [64, 128, 128]


@pytest.mark.parametrize(
    "kwargs", [{"width": 0.0}, {"features": 0}, {"in_channels": 0}, {"width": -1.0}]
)
def test_mnih_rejects_bad_arguments(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        MnihEncoder(**kwargs)


def test_uint8_input_matches_float_over_255_path(make_frames) -> None:
    enc = MnihEncoder()
    x = make_frames(5)
    out_u8 = enc(x)
    # The conv stack applied by hand to the [0, 1]-scaled float frames.
    reference = enc.fc(enc.conv(x.float() / 255.0))
    torch.testing.assert_close(out_u8, reference, rtol=0, atol=0)
    # A float frame on the same 0..255 scale gives the same features.
    torch.testing.assert_close(enc(x.float()), out_u8, rtol=0, atol=0)
    # Without the division the features would differ: the scaling really happens.
    assert not torch.allclose(enc.fc(enc.conv(x.float())), out_u8)


@pytest.mark.parametrize(
    "shape",
    [(4, 128, 128), (2, 3, 128, 128), (2, 4, 96, 96), (2, 4, 128, 127), (1, 2, 4, 128, 128)],
)
def test_mnih_wrong_shape_raises_with_shapes_in_message(shape: tuple[int, ...]) -> None:
    enc = MnihEncoder()
    with pytest.raises(ValueError) as info:
        enc(torch.zeros(shape, dtype=torch.uint8))
    message = str(info.value)
    assert "(B, 4, 128, 128)" in message
    assert str(shape) in message


def test_state_encoder_layers_and_shapes() -> None:
    enc = StateEncoder(29)
    linears = [m for m in enc.modules() if isinstance(m, nn.Linear)]
    assert [(fc.in_features, fc.out_features) for fc in linears] == [(29, 300), (300, 600)]
    assert enc.features == 600
    for batch in (1, 32):
        out = enc(torch.randn(batch, 29))
        assert out.shape == (batch, 600)
        assert (out >= 0).all()
    custom = StateEncoder(5, hidden=(16, 8, 4))
    assert custom.features == 4
    assert custom(torch.randn(3, 5)).shape == (3, 4)


@pytest.mark.parametrize("shape", [(29,), (4, 28), (2, 3, 29)])
def test_state_encoder_wrong_shape_raises(shape: tuple[int, ...]) -> None:
    enc = StateEncoder(29)
    with pytest.raises(ValueError, match=re.escape(str(shape))) as info:
        enc(torch.zeros(shape))
    assert "(B, 29)" in str(info.value)


@pytest.mark.parametrize("args", [(0,), (4, ()), (4, (8, 0))])
def test_state_encoder_rejects_bad_arguments(args: tuple) -> None:
    with pytest.raises(ValueError):
        StateEncoder(*args)


def test_mnih_init_keeps_the_signal_and_tells_frames_apart() -> None:
    # orthogonal rows, of norm √2 in the convolutions and 1 in the linear layer; zero biases
    enc = MnihEncoder()
    for m in enc.modules():
        if isinstance(m, (nn.Conv2d, nn.Linear)):
            w = m.weight.detach().reshape(m.weight.shape[0], -1)
            gram = w @ w.T if w.shape[0] <= w.shape[1] else w.T @ w
            norm = 1.0 if isinstance(m, nn.Linear) else 2.0
            assert torch.allclose(gram, norm * torch.eye(gram.shape[0]), atol=1e-3)
            assert torch.count_nonzero(m.bias) == 0
    # so features of ordinary frames are of unit order and differ from frame to frame: with
    # PyTorch's default init they come out near 0.01 and nearly equal for every input
    torch.manual_seed(0)
    base = torch.rand(1, 4, 1, 128) * 120 + 40  # a vertical gradient like a road scene
    frames = (base + torch.randn(16, 4, 128, 128) * 30).clamp(0, 255).to(torch.uint8)
    f = enc(frames)
    assert 0.05 < f.mean().item() < 5.0
    assert f.std(0).mean().item() > 0.02
