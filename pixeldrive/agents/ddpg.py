"""DDPG: a deterministic actor (tanh steer, sigmoid pedals) and a critic Q(s, a).

With `network.share_encoder` one CNN serves both: the critic loss trains it, the actor loss
does not (it sees detached features), and each update runs the encoder once on the batch and
once (target) on the next observations — no pass is repeated.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from copy import deepcopy
from typing import Any

import numpy as np
import torch
from torch import nn

from pixeldrive.actuation import ACTION_HIGH, ACTION_LOW
from pixeldrive.models import build_actor_critic
from pixeldrive.models.heads import BRAKE, limit_throttle

from ..config import TrainConfig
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
from .exploration import EpsilonSchedule
from .noise import BrakePulses, GaussianNoise, NoisyContinuousExploration, OrnsteinUhlenbeckNoise

# tanh(3) = 0.995 and sigmoid(-3) = 0.047: past this the squashing passes almost no gradient
SATURATION_AT = 3.0


def saturation(raw: torch.Tensor, at: float = SATURATION_AT) -> torch.Tensor:
    """mean(relu(|raw| − at)²): zero inside the squashing's working range, growing past it."""
    return torch.relu(raw.abs() - at).pow(2).mean()


class DDPGAgent(Agent):
    discrete = False
    twin = False

    def __init__(
        self,
        cfg: TrainConfig,
        obs_shape: tuple[int, ...],
        device: str | torch.device = "cpu",
        rng: np.random.Generator | None = None,
        action_bounds: tuple[list[float], list[float]] | None = None,
    ):
        super().__init__(cfg, obs_shape, device, rng or np.random.default_rng(cfg.seed))
        net = cfg.network
        critic = cfg.critic
        # None: the car's (steer, accel, brake); else a gym: env's box (its own actor head)
        self.action_bounds = action_bounds
        if action_bounds is None:
            self.action_low, self.action_high = ACTION_LOW, ACTION_HIGH
        else:
            self.action_low = np.asarray(action_bounds[0], np.float32)
            self.action_high = np.asarray(action_bounds[1], np.float32)
            s = cfg.strategy
            for name, value in (("network.brake_releases_throttle", net.brake_releases_throttle),
                                ("strategy.random_brake", s.random_brake),
                                ("strategy.brake_pulse", s.brake_pulse)):
                if value:
                    raise ValueError(f"{name}: the env's actions are not the car's controls "
                                     f"(a box of {len(self.action_low)}); it has no brake")
        own_critic_trunk = (len(obs_shape) == 1 and not net.share_encoder
                            and critic.state_hidden != net.state_hidden)
        self.ac = build_actor_critic(
            obs_shape,
            share_encoder=net.share_encoder,
            batch_norm=net.batch_norm,
            twin=self.twin,
            width=net.width,
            features=net.features,
            hidden=net.hidden,
            state_hidden=net.state_hidden,
            critic_hidden=critic.hidden,
            critic_batch_norm=critic.batch_norm,
            precision=resolve_precision(net.precision, device),
            brake_releases_throttle=net.brake_releases_throttle,
            action_bounds=action_bounds,
            critic_state_hidden=critic.state_hidden if own_critic_trunk else None,
        ).to(self.device)
        self.target = deepcopy(self.ac)
        self.target.requires_grad_(False)
        self.target.eval()
        opts = cfg.optimizers()
        self.actor_optimizer = make_optimizer(self.ac.actor_parameters(), opts["actor"])
        self.critic_optimizer = make_optimizer(self.ac.critic_parameters(), opts["critic"])
        s = cfg.strategy
        noise = (
            OrnsteinUhlenbeckNoise(s.theta, s.mu, s.sigma, s.dt, size=len(self.action_low),
                                   rng=self.rng)
            if s.method == "ornstein_uhlenbeck"
            else GaussianNoise(s.sigma, size=len(self.action_low), rng=self.rng)
        )
        schedule = EpsilonSchedule(
            s.epsilon,
            s.epsilon_decay_method,
            s.epsilon_decay,
            s.epsilon_decay_start,
            s.min_epsilon,
            s.epsilon_decay_per_step,
        )
        pulses = (None if s.brake_pulse is None
                  else BrakePulses(s.brake_pulse, s.brake_pulse_steps, rng=self.rng))
        self.explorer = NoisyContinuousExploration(noise, schedule, self.action_low,
                                                   self.action_high, pulses)
        self._bc_optimizer: torch.optim.Optimizer | None = None
        # set by the trainer with demonstrations.bc_weight: batches of demonstrations whose
        # controls the actor keeps imitating during RL
        self.bc_batches: Callable[[], Batch] | None = None
        self.bc_weight = 0.0
        # per-control weights of the cloning loss (steer, accel, brake; mean 1), set from
        # demonstrations.control_weights; None: the plain mean squared error
        self.bc_control_weights: np.ndarray | None = None

    @torch.no_grad()
    def policy(self, obs: np.ndarray) -> np.ndarray:
        actor = self.ac.actor
        was_training = actor.training
        actor.eval()
        a = actor(self._obs_tensor(obs))[0].float().cpu().numpy()
        actor.train(was_training)
        return a

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        a = self.policy(obs)
        return self._feasible(self.explorer.select(a)) if explore else a.astype(np.float32)

    def _feasible(self, a: np.ndarray) -> np.ndarray:
        """With `network.brake_releases_throttle`, the throttle capped at 1 − brake: the
        critic then learns only from actions the actor itself can output."""
        if self.cfg.network.brake_releases_throttle:
            return limit_throttle(torch.from_numpy(a[None]))[0].numpy()
        return a

    def random_action(self) -> np.ndarray:
        """Uniform controls; with `strategy.random_brake` P the brake is pressed (uniformly)
        with probability P and released otherwise: uniform brakes stop a car that uniform
        throttle drives, and a critic that only sees a standing car learns nothing."""
        a = self.rng.uniform(self.action_low, self.action_high).astype(np.float32)
        p = self.cfg.strategy.random_brake
        if p is not None and self.rng.random() >= p:
            a[BRAKE] = 0.0
        return self._feasible(a)

    def episode_start(self) -> None:
        self.explorer.reset()

    # -- the update -----------------------------------------------------------------------
    def _critic_features(self, net: nn.Module, obs: torch.Tensor):
        return net.critic.encode(obs)

    def _target_value(self, next_obs: torch.Tensor) -> torch.Tensor:
        t = self.target
        f = self._critic_features(t, next_obs)
        actor_f = f if t.shares_encoder else t.actor.encode(next_obs)
        next_a = t.actor.act_from_features(actor_f)
        return t.critic.q_from_features(f, next_a).squeeze(1)

    def _critic_loss(self, f, actions: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, float]:
        q = self.ac.critic.q_from_features(f, actions).squeeze(1)
        return td_loss(q, y, self.cfg.loss), q.mean().item()

    def _actor_q(self, f, actions: torch.Tensor) -> torch.Tensor:
        return self.ac.critic.q_from_features(f, actions)

    def update(self, batch: Batch, policy_gradient: bool = True) -> dict[str, float]:
        b = batch_tensors(batch, self.device)
        with torch.no_grad():
            y = b["rewards"] + b["discounts"] * self._target_value(b["next_obs"])
        f = self._critic_features(self.ac, b["obs"])
        critic_loss, q_mean = self._critic_loss(f, b["actions"].float(), y)
        grad = clip_and_step(
            critic_loss, self.critic_optimizer, self.ac.critic_parameters(), self.cfg.clip_grad_norm
        )
        metrics = {"critic_loss": critic_loss.item(), "q": q_mean, "grad_norm": grad}
        self.updates += 1
        tau = self.cfg.soft_target_update_rate
        if self._actor_due():
            if policy_gradient:
                metrics["actor_loss"] = self._actor_step(b["obs"], f)
            if tau is not None:
                soft_update(self.target, self.ac, tau)
        if tau is None and self.updates % self.cfg.target_update_interval == 0:
            hard_update(self.target, self.ac)
        return metrics

    def _actor_due(self) -> bool:
        return True

    def _forecast_actor_loss(self, obs: torch.Tensor) -> torch.Tensor | None:
        """A look-ahead term for the actor loss (FORK's); plain DDPG and TD3 have none."""
        return None

    def pretrain_update(self, batch: Batch, margin: float, td: bool = True) -> dict[str, float]:
        """A critic step on the demonstrated transitions, then behaviour cloning of the actor.

        The actor follows the demonstrations alone here: a policy gradient from a critic that
        has not learned yet would pull it elsewhere. Cloning trains the actor's encoder too
        (shared or not): the demonstrations are the supervision it lacks before any reward.
        Without `td` the critic is left alone: behaviour cloning only, at half the cost.
        """
        metrics = self.update(batch, policy_gradient=False) if td else {}
        if self._bc_optimizer is None:
            self._bc_optimizer = make_optimizer(self.ac.actor.parameters(),
                                                self.cfg.optimizers()["actor"])
        obs = torch.from_numpy(np.ascontiguousarray(batch.obs)).to(self.device)
        target = torch.from_numpy(np.ascontiguousarray(batch.actions)).float().to(self.device)
        loss = self._cloning_loss(self.ac.actor(obs), target)
        clip_and_step(loss, self._bc_optimizer, list(self.ac.actor.parameters()),
                      self.cfg.clip_grad_norm)
        return {**metrics, "loss": loss.item()}

    def _cloning_loss(self, predicted: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Mean squared error to the demonstrated controls, each control weighted by
        `bc_control_weights` (mean 1, so equal weights are the plain MSE): a driver whose
        steer varies by 0.05 and pedals by 0.4 would otherwise be cloned for its pedals.
        NaN targets are left out of the mean."""
        w = torch.ones(predicted.shape[-1], dtype=predicted.dtype, device=predicted.device)
        if self.bc_control_weights is not None:
            w = torch.as_tensor(self.bc_control_weights, dtype=predicted.dtype,
                                device=predicted.device)
        # a NaN target is a control the demonstration does not teach (steer_only_from)
        taught = torch.isfinite(target)
        error = torch.where(taught, predicted - target, torch.zeros_like(predicted))
        return (error ** 2 * w).sum() / (taught * w).sum().clamp_min(1e-12) * w.mean()

    def _actor_step(self, obs: torch.Tensor, critic_f) -> float:
        ac = self.ac
        # the actor loss never trains a shared encoder: it sees detached features
        if ac.shares_encoder:
            f_c = (
                critic_f.detach()
                if isinstance(critic_f, torch.Tensor)
                else tuple(x.detach() for x in critic_f)
            )
            actor_f = f_c if isinstance(f_c, torch.Tensor) else f_c[0]
        else:
            actor_f = ac.actor.encode(obs)
            f_c = (
                critic_f.detach()
                if isinstance(critic_f, torch.Tensor)
                else tuple(x.detach() for x in critic_f)
            )
        raw = ac.actor.raw_from_features(actor_f)
        a = ac.actor.head.squash(raw)
        q = self._actor_q(f_c, a)
        if self.bc_batches is None or not self.bc_weight:
            loss = -q.mean()
        else:
            # TD3+BC: Q scaled to unit size so that bc_weight means the same at any reward
            # scale; the demonstrations keep the actor near what it was cloned to do while
            # the critic's action gradients are still wrong away from the demonstrated actions
            demo = self.bc_batches()
            d_obs = torch.from_numpy(np.ascontiguousarray(demo.obs)).to(self.device)
            d_act = torch.from_numpy(np.ascontiguousarray(demo.actions)).float().to(self.device)
            # like the Q term, never through a shared encoder (the actor optimizer leaves it out)
            bc = self._cloning_loss(ac.actor(d_obs, detach_features=ac.shares_encoder), d_act)
            loss = -q.mean() / q.abs().mean().detach().clamp_min(1e-6) + self.bc_weight * bc
        forecast = self._forecast_actor_loss(obs)
        if forecast is not None:
            loss = loss + forecast
        if self.cfg.saturation_penalty:
            loss = loss + self.cfg.saturation_penalty * saturation(raw)
        clip_and_step(loss, self.actor_optimizer, ac.actor_parameters(), self.cfg.clip_grad_norm)
        return loss.item()

    # -- bookkeeping ------------------------------------------------------------------------
    @property
    def exploration_value(self) -> float:
        return self.explorer.epsilon

    def observe_step(self, episode_ended: bool) -> None:
        self.explorer.schedule.observe(episode_ended)

    def modules(self) -> dict[str, nn.Module]:
        return {"actor": self.ac.actor, "critic": self.ac.critic, "target": self.target}

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"actor": self.actor_optimizer, "critic": self.critic_optimizer}

    def exploration_state(self) -> dict[str, Any]:
        return self.explorer.state_dict()

    def load_exploration_state(self, state: Mapping[str, Any]) -> None:
        self.explorer.load_state_dict(state)
