"""What every agent shares: optimizers, target updates, losses, the `Agent` interface.

An agent owns its networks, their targets, their optimizers and its exploration; the training
loop (`pixeldrive.train`) owns the env, the replay memory and the counters. The loop talks to
an agent only through `act`, `update`, `episode_start` and the state-dict methods below.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
import torch
from torch import nn

from ..config import TrainConfig
from ..config_sections import OptimizerConfig
from .batch import Batch


def resolve_precision(precision: str, device: str | torch.device) -> str:
    """"auto" → "bf16" where bfloat16 runs natively on `device`, else "fp32"."""
    from pixeldrive.models.encoders import bf16_supported

    if precision == "auto":
        return "bf16" if bf16_supported(device) else "fp32"
    return precision


def make_optimizer(params: Iterable[nn.Parameter], cfg: OptimizerConfig) -> torch.optim.Optimizer:
    params = list(params)
    # the fused Adam kernels take a quarter off an update of the pixel networks on CPU
    fused = all(p.device.type in ("cpu", "cuda") for p in params)
    if cfg.optimizer == "adam":
        return torch.optim.Adam(params, lr=cfg.learning_rate, weight_decay=cfg.weight_decay,
                                fused=fused)
    if cfg.optimizer == "adamw":
        return torch.optim.AdamW(params, lr=cfg.learning_rate, weight_decay=cfg.weight_decay,
                                 fused=fused)
    if cfg.optimizer == "rmsprop":
        return torch.optim.RMSprop(params, lr=cfg.learning_rate, weight_decay=cfg.weight_decay)
    return torch.optim.SGD(params, lr=cfg.learning_rate, weight_decay=cfg.weight_decay)


@torch.no_grad()
def soft_update(target: nn.Module, online: nn.Module, tau: float) -> None:
    """target ← τ·online + (1 − τ)·target, buffers (batch-norm statistics) copied."""
    for t, o in zip(target.parameters(), online.parameters(), strict=True):
        t.lerp_(o, tau)
    for t, o in zip(target.buffers(), online.buffers(), strict=True):
        t.copy_(o)


@torch.no_grad()
def hard_update(target: nn.Module, online: nn.Module) -> None:
    target.load_state_dict(online.state_dict())


def td_loss(prediction: torch.Tensor, target: torch.Tensor, kind: str) -> torch.Tensor:
    if kind == "huber":
        return nn.functional.smooth_l1_loss(prediction, target)
    return nn.functional.mse_loss(prediction, target)


def clip_and_step(
    loss: torch.Tensor,
    optimizer: torch.optim.Optimizer,
    params: list[nn.Parameter],
    max_norm: float | None,
) -> float:
    """Backward, optional gradient-norm clipping, step; returns the gradient norm."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    norm = nn.utils.clip_grad_norm_(params, max_norm if max_norm else float("inf"))
    optimizer.step()
    return float(norm)


def batch_tensors(batch: Batch, device: torch.device) -> dict[str, torch.Tensor]:
    """Replay batch → tensors; observations stay uint8 (the encoder scales them)."""
    return {
        "obs": torch.from_numpy(np.ascontiguousarray(batch.obs)).to(device),
        "actions": torch.from_numpy(np.ascontiguousarray(batch.actions)).to(device),
        "rewards": torch.from_numpy(batch.rewards).to(device),
        "next_obs": torch.from_numpy(np.ascontiguousarray(batch.next_obs)).to(device),
        "discounts": torch.from_numpy(batch.discounts).to(device),
    }


class Agent(ABC):
    """The interface the training loop, evaluation and play use."""

    discrete: bool

    def __init__(
        self,
        cfg: TrainConfig,
        obs_shape: tuple[int, ...],
        device: str | torch.device,
        rng: np.random.Generator,
    ) -> None:
        self.cfg = cfg
        self.obs_shape = tuple(obs_shape)
        self.device = torch.device(device)
        self.rng = rng
        self.updates = 0

    def _obs_tensor(self, obs: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(obs)[None]).to(self.device)

    @abstractmethod
    def act(self, obs: np.ndarray, explore: bool) -> Any:
        """An env action for one observation; with `explore`, the exploration strategy's."""

    def greedy(self) -> Callable[[np.ndarray], Any]:
        """The policy without exploration as an action function: what evaluation, play and
        recording drive with."""
        return lambda obs: self.act(obs, explore=False)

    @abstractmethod
    def update(self, batch: Batch) -> dict[str, float]:
        """One gradient step on a replay batch; returns scalar metrics."""

    @abstractmethod
    def pretrain_update(self, batch: Batch, margin: float, td: bool = True) -> dict[str, float]:
        """One step on demonstrations: imitation of the demonstrated action, plus (with `td`)
        the RL loss on the demonstrated transitions."""

    @abstractmethod
    def episode_start(self) -> None:
        """Called at every reset (OU noise restarts here)."""

    @property
    @abstractmethod
    def exploration_value(self) -> float:
        """ε (or the noise scale) right now, for the progress display."""

    @abstractmethod
    def observe_step(self, episode_ended: bool) -> None:
        """Advance the exploration schedule by one env step."""

    # -- checkpointing ---------------------------------------------------------------------
    @abstractmethod
    def modules(self) -> dict[str, nn.Module]:
        """Every network to save, targets included, by name."""

    @abstractmethod
    def optimizers(self) -> dict[str, torch.optim.Optimizer]: ...

    @abstractmethod
    def exploration_state(self) -> dict[str, Any]: ...

    @abstractmethod
    def load_exploration_state(self, state: Mapping[str, Any]) -> None: ...

    def policy_module(self) -> nn.Module:
        """The network that maps observations to actions (what `play` needs)."""
        return self.modules()["online"] if "online" in self.modules() else self.modules()["actor"]

    @torch.no_grad()
    def greedy_actions(self, obs: np.ndarray, chunk: int = 256) -> np.ndarray:
        """Greedy actions for a batch of observations: (n,) indices or (n, 3) controls.

        The same choices as `act(o, explore=False)` for each `o`, in batched forward passes.
        """
        net = self.policy_module()
        was_training = net.training
        net.eval()
        out = []
        try:
            for i in range(0, len(obs), chunk):
                x = torch.from_numpy(np.ascontiguousarray(obs[i:i + chunk])).to(self.device)
                y = net(x).float()
                out.append((y.argmax(1) if self.discrete else y).cpu().numpy())
        finally:
            net.train(was_training)
        return np.concatenate(out) if out else np.zeros((0,) if self.discrete else (0, 3))

    def anneal_learning_rates(self, steps: int, start: int) -> None:
        """Set each optimizer whose config has a `final_learning_rate` to the linear blend of
        its two rates: `learning_rate` at env step `start` (the first update),
        `final_learning_rate` at its `decay_steps` (default: the run's `total_steps`) and after."""
        configs = self.cfg.optimizers()
        for name, optimizer in self.optimizers().items():
            c = configs.get(name)
            if c is None or c.final_learning_rate is None:
                continue
            end = c.decay_steps or self.cfg.total_steps
            t = min(max((steps - start) / max(end - start, 1), 0.0), 1.0)
            lr = c.learning_rate + (c.final_learning_rate - c.learning_rate) * t
            for group in optimizer.param_groups:
                group["lr"] = lr

    def train_mode(self, training: bool) -> None:
        for name, m in self.modules().items():
            if not name.startswith("target"):
                m.train(training)
