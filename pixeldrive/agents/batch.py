"""`Batch`: the minibatch every agent's update takes, whatever memory or dataset it came
from (`ReplayMemory.sample`, the demonstrations)."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    import torch


class Batch(NamedTuple):
    """A minibatch; B is the batch size.

    For image observations ``obs`` and ``next_obs`` are the two halves of one (B, 2 * stack,
    H, W) array: disjoint views, not C-contiguous along the batch axis.
    """

    obs: np.ndarray  # (B, *obs_shape), the observation dtype (images: a view, see above)
    actions: np.ndarray  # (B, *action_shape), the action dtype
    rewards: np.ndarray  # (B,) float32, the n-step discounted reward sum
    next_obs: np.ndarray  # (B, *obs_shape), the observation after the summed steps
    terminated: np.ndarray  # (B,) float32, 1.0 where the episode terminated within them
    discounts: np.ndarray  # (B,) float32, gamma**steps, 0.0 where terminated
    indices: np.ndarray  # (B,) int64, position in the stream of added transitions

    def to_torch(self, device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
        """The batch as tensors on ``device``; observations stay uint8 for the network to scale."""
        import torch

        return {
            name: torch.as_tensor(value, device=device) for name, value in self._asdict().items()
        }
