"""Small helpers shared by the model modules: parameter counting and input checks."""

from __future__ import annotations

import torch
from torch import nn


def count_parameters(module: nn.Module, trainable_only: bool = False) -> int:
    """Number of scalar parameters in ``module``.

    A tensor shared between submodules (e.g. one encoder used by an actor and a critic)
    is counted once, because ``nn.Module.parameters`` yields each tensor once.
    """
    return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)


def check_batch_vectors(name: str, x: torch.Tensor, width: int, what: str = "input") -> None:
    """Raise ``ValueError`` unless ``x`` has shape ``(B, width)``."""
    if x.ndim != 2 or x.shape[1] != width:
        raise ValueError(f"{name} expected {what} of shape (B, {width}), got {tuple(x.shape)}")


def check_same_batch(name: str, a: torch.Tensor, b: torch.Tensor) -> None:
    """Raise ``ValueError`` unless the two tensors have the same batch size."""
    if a.shape[0] != b.shape[0]:
        raise ValueError(
            f"{name} got features with batch size {a.shape[0]} but actions with batch size "
            f"{b.shape[0]} (features {tuple(a.shape)}, actions {tuple(b.shape)})"
        )


def check_batch_norm_batch(name: str, module: nn.Module, x: torch.Tensor, used: bool) -> None:
    """Give a clear error where batch norm in train mode would see a single sample.

    BatchNorm1d cannot estimate batch statistics from one sample; acting in the
    environment one observation at a time needs the module in ``eval()`` mode.
    """
    if used and module.training and x.shape[0] < 2:
        raise ValueError(
            f"{name} uses batch norm and is in train mode, which needs a batch of at least 2; "
            f"got input of shape {tuple(x.shape)}. Call .eval() to act on single observations."
        )
