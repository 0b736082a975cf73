"""Fixtures for the models tests: the repo root on sys.path, fixed seeds, sample batches."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

# The project is not installed into the venv; the repo root makes `models` importable.
_REPO_ROOT = str(Path(__file__).resolve().parents[2])
if _REPO_ROOT not in sys.path:
    sys.path.insert(0, _REPO_ROOT)


@pytest.fixture(autouse=True)
def _seed() -> None:
    torch.manual_seed(0)


def _frames(batch: int, channels: int = 4, size: int = 128) -> torch.Tensor:
    return torch.randint(0, 256, (batch, channels, size, size), dtype=torch.uint8)


def _actions(batch: int) -> torch.Tensor:
    steer = torch.rand(batch, 1) * 2 - 1
    pedals = torch.rand(batch, 2)
    return torch.cat([steer, pedals], dim=1)


@pytest.fixture
def make_frames() -> Callable[..., torch.Tensor]:
    """Factory for random uint8 frame stacks of shape (batch, channels, size, size)."""
    return _frames


@pytest.fixture
def make_actions() -> Callable[[int], torch.Tensor]:
    """Factory for random (batch, 3) actions in the controller ranges."""
    return _actions
