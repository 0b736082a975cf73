"""Observation encoders: they turn an observation batch into a flat feature batch.

Every encoder exposes ``.features`` (the size of its output vector), so heads and
composite networks can be sized from it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from .utils import check_batch_vectors

# (out_channels, kernel, stride) of the three conv layers of the pixel encoder.
MNIH_CONV_SPEC: tuple[tuple[int, int, int], ...] = ((32, 16, 4), (64, 7, 2), (64, 3, 1))


def conv_output_size(size: int, kernel: int, stride: int) -> int:
    """Side length after an unpadded convolution; zero or less means the input is too small."""
    return (size - kernel) // stride + 1


def mnih_min_input_size() -> int:
    """Smallest square input that leaves at least one pixel after the three conv layers."""
    size = 1
    for _, kernel, stride in reversed(MNIH_CONV_SPEC):
        size = (size - 1) * stride + kernel
    return size


PRECISIONS = ("fp32", "bf16")


def bf16_supported(device: str | torch.device = "cpu") -> bool:
    """Whether bfloat16 autocast is fast (native) on `device`."""
    device = torch.device(device)
    if device.type == "cuda":
        return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
    if device.type == "cpu":
        return _cpu_has_native_bf16()
    return False


def _cpu_has_native_bf16() -> bool:
    # oneDNN reports bf16 support on any AVX-512 core, but without the bf16 instructions
    # (avx512_bf16, AMX) it converts in software: on such a Xeon an update of the Q network
    # at batch 32 takes 1.5x as long in bf16 as in fp32, an acting forward pass 2.1x
    # (benchmarks/precision.py)
    capabilities = getattr(torch.cpu, "get_capabilities", None)
    if capabilities is not None:
        caps = capabilities()
        arch = str(caps.get("architecture", "")).lower()
        if "x86" in arch or arch in ("amd64", "i386", "i686"):
            return bool(caps.get("avx512_bf16") or caps.get("amx_bf16"))
        if "arm" in arch or "aarch64" in arch:
            return bool(caps.get("bf16") or caps.get("sve_bf16"))
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def relu_init(module: nn.Module) -> None:
    """Orthogonal weights and zero biases: the ReLU gain √2 for the convolutions, 1 for the
    linear layers.

    PyTorch's default init shrinks the signal by about √3 per layer; through the four layers
    of the Mnih encoder the 512 features of two different frames then differ by well under a
    percent of their size, and learning from pixels stalls at predicting the mean (as the
    Atari DQN implementations found, which use this init).
    """
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.Linear)):
            # the last layer at gain 1: features about as large as the conv signal, not √2 more
            gain = 1.0 if isinstance(m, nn.Linear) else math.sqrt(2.0)
            nn.init.orthogonal_(m.weight, gain=gain)
            nn.init.zeros_(m.bias)


class MnihEncoder(nn.Module):
    """Convolutional pixel encoder in the style of Mnih et al. (DQN), sized for 128x128 frames.

    Layers: conv 32@16x16 stride 4 -> conv 64@7x7 stride 2 -> conv 64@3x3 stride 1 ->
    flatten -> linear ``features``; ReLU after every layer. ``width`` multiplies the
    conv channel counts. For a 128x128 input the conv stack yields 64x10x10 = 6400 values.

    Input: ``(B, in_channels, input_size, input_size)``, uint8 or float, on the 0..255
    pixel scale; the model divides by 255 itself so a replay buffer can store uint8.
    Output: ``(B, features)`` float32.

    ``precision="bf16"`` runs the convolutions and the linear layer under bfloat16
    autocast (weights and gradients stay float32): on CPUs with native bf16 support this
    is 2-3x faster than float32, and the heads that turn features into Q values or
    actions stay in float32, so value resolution is not lost.
    """

    def __init__(
        self,
        in_channels: int = 4,
        input_size: int = 128,
        width: float = 1.0,
        features: int = 512,
        precision: str = "fp32",
    ) -> None:
        super().__init__()
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        self.precision = precision
        if in_channels < 1:
            raise ValueError(f"in_channels must be at least 1, got {in_channels}")
        if not width > 0:
            raise ValueError(f"width must be positive, got {width}")
        if features < 1:
            raise ValueError(f"features must be at least 1, got {features}")
        min_size = mnih_min_input_size()
        if input_size < min_size:
            raise ValueError(
                f"input_size={input_size} is smaller than the receptive field of MnihEncoder; "
                f"it needs input_size >= {min_size}"
            )

        layers: list[nn.Module] = []
        channels = in_channels
        side = input_size
        for out_channels, kernel, stride in MNIH_CONV_SPEC:
            scaled = max(1, round(out_channels * width))
            layers += [nn.Conv2d(channels, scaled, kernel, stride), nn.ReLU()]
            channels = scaled
            side = conv_output_size(side, kernel, stride)
        self.conv = nn.Sequential(*layers)
        self.conv_output_shape: tuple[int, int, int] = (channels, side, side)
        self.flatten_size: int = channels * side * side
        self.fc = nn.Sequential(nn.Flatten(), nn.Linear(self.flatten_size, features), nn.ReLU())
        relu_init(self)

        self.in_channels = in_channels
        self.input_size = input_size
        self.width = width
        self.features = features

    def _check_input(self, obs: torch.Tensor) -> None:
        expected = (self.in_channels, self.input_size, self.input_size)
        if obs.ndim != 4 or tuple(obs.shape[1:]) != expected:
            raise ValueError(
                f"MnihEncoder expected obs of shape (B, {expected[0]}, {expected[1]}, "
                f"{expected[2]}), got {tuple(obs.shape)}"
            )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        self._check_input(obs)
        dtype = self.fc[1].weight.dtype
        x = obs.to(dtype) / 255.0
        if self.precision == "bf16":
            with torch.autocast(device_type=x.device.type, dtype=torch.bfloat16):
                return self.fc(self.conv(x)).to(dtype)
        return self.fc(self.conv(x))


class StateEncoder(nn.Module):
    """MLP trunk for a low-dimensional state vector (TORCS-like sensors).

    Layers: ``state_dim -> hidden[0] -> hidden[1] ...`` with ReLU after each.
    Input ``(B, state_dim)`` float; output ``(B, hidden[-1])``.
    """

    def __init__(self, state_dim: int, hidden: Sequence[int] = (300, 600)) -> None:
        super().__init__()
        if state_dim < 1:
            raise ValueError(f"state_dim must be at least 1, got {state_dim}")
        hidden = tuple(int(h) for h in hidden)
        if not hidden or min(hidden) < 1:
            raise ValueError(f"hidden must be a non-empty sequence of positive sizes, got {hidden}")
        layers: list[nn.Module] = []
        size = state_dim
        for h in hidden:
            layers += [nn.Linear(size, h), nn.ReLU()]
            size = h
        self.net = nn.Sequential(*layers)
        self.state_dim = state_dim
        self.hidden = hidden
        self.features = hidden[-1]

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        check_batch_vectors("StateEncoder", state, self.state_dim, what="state")
        dtype = self.net[0].weight.dtype
        return self.net(state.to(dtype))
