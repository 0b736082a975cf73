"""Make the repository root importable; a fresh small sim dataset per test."""

import sys
from pathlib import Path

import pytest

ROOT = str(Path(__file__).resolve().parents[2])
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from datahelpers import record_sim  # noqa: E402


@pytest.fixture
def sim_dataset(tmp_path):
    """A fresh 3-episode dataset of random driving, and what the env returned."""
    path = tmp_path / "ds"
    return path, record_sim(path, episodes=3, max_steps=30)
