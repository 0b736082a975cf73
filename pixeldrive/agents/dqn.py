"""DQN, Double DQN and Dueling Double DQN over a discrete action set (e.g. `Discretize1053`).

The three differ in two lines: the dueling head (`network.dueling`) and, for the double
variants, choosing the next action with the online network and scoring it with the target.
"""

from __future__ import annotations

from collections.abc import Mapping
from copy import deepcopy
from typing import Any

import numpy as np
import torch
from torch import nn

from pixeldrive.models import build_q_network

from ..config import TrainConfig
from ..envs.wrappers import brake_weights
from .base import (
    Agent,
    batch_tensors,
    clip_and_step,
    hard_update,
    make_optimizer,
    resolve_precision,
    soft_update,
    td_loss,
)
from .batch import Batch
from .exploration import EpsilonGreedy, EpsilonSchedule


class DQNAgent(Agent):
    discrete = True

    def __init__(
        self,
        cfg: TrainConfig,
        obs_shape: tuple[int, ...],
        n_actions: int,
        device: str | torch.device = "cpu",
        rng: np.random.Generator | None = None,
    ):
        super().__init__(cfg, obs_shape, device, rng or np.random.default_rng(cfg.seed))
        net = cfg.network
        self.n_actions = n_actions
        self.double = cfg.algorithm in ("ddqn", "d3qn")
        self.online = build_q_network(
            obs_shape,
            n_actions,
            dueling=net.dueling,
            width=net.width,
            features=net.features,
            hidden=net.hidden if net.dueling else None,
            state_hidden=net.state_hidden,
            precision=resolve_precision(net.precision, device),
        ).to(self.device)
        self.target = deepcopy(self.online)
        self.target.requires_grad_(False)
        self.optimizer = make_optimizer(self.online.parameters(), cfg.optimizers()["q"])
        s, d = cfg.strategy, cfg.env.discrete
        if s.random_brake is not None and n_actions != d.n_actions:
            raise ValueError(f"strategy.random_brake: the env has {n_actions} actions, not the "
                             f"{d.n_actions} of env.discrete's control grid")
        self.explorer = EpsilonGreedy(
            n_actions,
            EpsilonSchedule(
                s.epsilon,
                s.epsilon_decay_method,
                s.epsilon_decay,
                s.epsilon_decay_start,
                s.min_epsilon,
                s.epsilon_decay_per_step,
            ),
            rng=self.rng,
            weights=None if s.random_brake is None else brake_weights(
                (d.steer, d.accel, d.brake), s.random_brake),
            hold=s.random_hold, max_hold=s.random_hold_max,
        )

    @torch.no_grad()
    def q_values(self, obs: np.ndarray) -> np.ndarray:
        was_training = self.online.training
        self.online.eval()
        q = self.online(self._obs_tensor(obs))[0].float().cpu().numpy()
        self.online.train(was_training)
        return q

    def act(self, obs: np.ndarray, explore: bool) -> int:
        # decide first: a random action needs no forward pass
        if explore and (action := self.explorer.explore()) is not None:
            return action
        return int(np.argmax(self.q_values(obs)))

    def update(self, batch: Batch) -> dict[str, float]:
        return self._step(batch, margin=None)

    def pretrain_update(self, batch: Batch, margin: float, td: bool = True) -> dict[str, float]:
        return self._step(batch, margin=margin, td=td)

    def _step(self, batch: Batch, margin: float | None, td: bool = True) -> dict[str, float]:
        b = batch_tensors(batch, self.device)
        actions = b["actions"].long().view(-1, 1)
        q_all = self.online(b["obs"])
        q = q_all.gather(1, actions).squeeze(1)
        loss = self._td_loss(b, q) if td else torch.zeros((), device=q.device)
        if margin is not None:
            # large-margin imitation: the demonstrated action must beat every other by `margin`
            bonus = torch.full_like(q_all, margin).scatter_(1, actions, 0.0)
            loss = loss + ((q_all + bonus).max(dim=1).values - q).mean()
        grad = clip_and_step(
            loss, self.optimizer, list(self.online.parameters()), self.cfg.clip_grad_norm
        )
        self.updates += 1
        if self.cfg.soft_target_update_rate is not None:
            soft_update(self.target, self.online, self.cfg.soft_target_update_rate)
        elif self.updates % self.cfg.target_update_interval == 0:
            hard_update(self.target, self.online)
        return {"loss": loss.item(), "q": q.mean().item(), "grad_norm": grad}

    def _td_loss(self, b: dict[str, torch.Tensor], q: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            next_target = self.target(b["next_obs"])
            if self.double:
                best = self.online(b["next_obs"]).argmax(dim=1, keepdim=True)
            else:
                best = next_target.argmax(dim=1, keepdim=True)
            next_q = next_target.gather(1, best).squeeze(1)
            y = b["rewards"] + b["discounts"] * next_q
        return td_loss(q, y, self.cfg.loss)

    def episode_start(self) -> None:
        self.explorer.end_hold()

    @property
    def exploration_value(self) -> float:
        return self.explorer.schedule.value

    def observe_step(self, episode_ended: bool) -> None:
        self.explorer.schedule.observe(episode_ended)

    def modules(self) -> dict[str, nn.Module]:
        return {"online": self.online, "target": self.target}

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"q": self.optimizer}

    def exploration_state(self) -> dict[str, Any]:
        return self.explorer.state_dict()

    def load_exploration_state(self, state: Mapping[str, Any]) -> None:
        self.explorer.load_state_dict(state)
