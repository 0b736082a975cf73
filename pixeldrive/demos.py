"""Learning from demonstrations: seed the replay memory and pretrain from a recorded dataset.

Two uses, selected in a training config's `demonstrations` section (both by default):

* seeding: every demonstrated transition goes into the replay memory before the first env
  step, so the first updates already see good driving;
* pretraining: `pretrain_updates` gradient steps on the demonstrations alone before any env
  step. The DQN family adds a large-margin loss on the demonstrated action to its TD loss
  (as DQfD does): max_a [Q(s, a) + margin·(a ≠ a_E)] − Q(s, a_E). DDPG/TD3 train the actor
  (its encoder included) to reproduce the demonstrated controls, and the critic on the
  demonstrated transitions' TD targets.

Demonstrated steps are counted apart from env steps (`demo_steps` in the run's counters), so
a budget comparison can include them.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .agents import Agent
from .agents.augment import ViewShift
from .agents.replay import ReplayMemory
from .data import Dataset
from .fileio import atomic_write_text

if TYPE_CHECKING:
    from .config import TrainConfig
    from .config_sections import ViewShiftConfig
    from .train import Trainer


@dataclass
class Demonstrations:
    """Transitions of a dataset as arrays the replay memory takes, actions in the agent's form."""

    obs: list[np.ndarray]
    actions: np.ndarray  # (n,) int64 indices for the DQN family, (n, 3) float32 otherwise
    controls: np.ndarray  # (n, 3) float32: the demonstrated steer, accel, brake
    rewards: np.ndarray
    next_obs: list[np.ndarray]
    terminated: np.ndarray
    truncated: np.ndarray
    episodes: np.ndarray  # episode index of each transition
    # the controller that drove each episode, from its recording's meta ("expert", "game"…)
    controllers: dict[int, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.rewards)

    def split(self, held_out_episodes: int) -> tuple[Demonstrations, Demonstrations]:
        """(train, held out): the last `held_out_episodes` episodes are held out."""
        eps = sorted(set(self.episodes.tolist()))
        held = set(eps[len(eps) - held_out_episodes:]) if held_out_episodes else set()
        mask = np.array([e in held for e in self.episodes])
        return self._select(~mask), self._select(mask)

    def _select(self, mask: np.ndarray) -> Demonstrations:
        idx = np.flatnonzero(mask)
        return Demonstrations([self.obs[i] for i in idx], self.actions[idx], self.controls[idx],
                              self.rewards[idx],
                              [self.next_obs[i] for i in idx], self.terminated[idx],
                              self.truncated[idx], self.episodes[idx], self.controllers)

    def pedals_unsupervised(self, controllers: Sequence[str]) -> Demonstrations:
        """A copy whose accel and brake are NaN in the episodes driven by `controllers`: the
        cloning loss then learns only their steer (`demonstrations.steer_only_from`)."""
        names = set(controllers)
        drop = [e for e, c in self.controllers.items() if c in names]
        actions = self.actions.astype(np.float32, copy=True)
        actions[np.isin(self.episodes, drop), 1:] = np.nan
        return Demonstrations(self.obs, actions, self.controls, self.rewards, self.next_obs,
                              self.terminated, self.truncated, self.episodes, self.controllers)


def load_demonstrations(path: str, obs_shape: Sequence[int], action_table: np.ndarray | None,
                        max_episodes: int | None = None) -> Demonstrations:
    """Read a dataset for an agent with `obs_shape` observations.

    `action_table` is the (n_actions, 3) controls table of a discrete agent; continuous
    demonstrated controls are mapped to its nearest row. None for DDPG/TD3.
    """
    ds = Dataset(path)
    stack = int(obs_shape[0])
    obs, next_obs, actions, rewards, term, trunc, episodes = [], [], [], [], [], [], []
    controllers: dict[int, str] = {}
    for k, ep in enumerate(ds.episodes()):
        if max_episodes is not None and k >= max_episodes:
            break
        if tuple(ep.frames.shape[1:]) != tuple(obs_shape[1:]):
            raise ValueError(f"demonstrations {path}: episode {ep.index} has "
                             f"{ep.frames.shape[1:]} frames, the agent sees {tuple(obs_shape[1:])}")
        controllers[ep.index] = str(ep.meta.get("controller", ""))
        for step in ep.transitions(stack):
            obs.append(step.obs)
            next_obs.append(step.next_obs)
            actions.append(step.action)
            rewards.append(step.reward)
            term.append(step.terminated)
            trunc.append(step.truncated or _cut_short(step, ep.steps))
            episodes.append(ep.index)
    if not rewards:
        raise ValueError(f"demonstrations {path}: the dataset holds no transitions")
    controls = np.asarray(actions, np.float32)
    acts = controls
    if action_table is not None:
        acts = nearest_rows(action_table, controls)
    return Demonstrations(obs, acts, controls, np.asarray(rewards, np.float32), next_obs,
                          np.asarray(term, bool), np.asarray(trunc, bool),
                          np.asarray(episodes, np.int64), controllers)


def nearest_rows(table: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """Index of the row of a (n_actions, 3) controls table nearest to each control triple."""
    d = ((controls[:, None, :] - table[None, :, :]) ** 2).sum(-1)
    return d.argmin(axis=1).astype(np.int64)


def _cut_short(step: Any, n: int) -> bool:
    """A recording can stop mid-episode; its last step then ends the episode for stacking."""
    return step.t == n - 1 and not step.terminated


def fill_memory(memory: ReplayMemory, demos: Demonstrations) -> int:
    for i in range(len(demos)):
        memory.add(demos.obs[i], demos.actions[i], float(demos.rewards[i]), demos.next_obs[i],
                   bool(demos.terminated[i]), bool(demos.truncated[i]))
    return len(demos)


def demo_memory(demos: Demonstrations, obs_shape: Sequence[int], discrete: bool,
                n_step: int, gamma: float, seed: int, random_shift: int = 0,
                mirror_action: Callable[[np.ndarray], np.ndarray] | None = None,
                view_shift: ViewShift | None = None) -> ReplayMemory:
    """The demonstrations in a replay memory that samples them with the run's augmentations
    (`mirror_action`: half of each batch mirrored, see `replay_memory.random_flip`;
    `view_shift`: synthetic recoveries, see `demonstrations.view_shift`)."""
    memory = ReplayMemory(len(demos) + 1, tuple(obs_shape),
                          action_shape=() if discrete else (3,),
                          action_dtype=np.int64 if discrete else np.float32, seed=seed,
                          n_step=n_step, gamma=gamma, random_shift=random_shift,
                          mirror_action=mirror_action, view_shift=view_shift)
    fill_memory(memory, demos)
    return memory


def pretrain(agent: Agent, memory: ReplayMemory, updates: int, batch_size: int,
             margin: float, on_update: Callable[[int, float], None] | None = None,
             td: bool = True) -> dict[str, float]:
    """`updates` supervised + TD steps on the demonstrations; the mean of the last 100 losses.

    `on_update(done, loss)` reports progress after every update.
    """
    losses: list[float] = []
    for k in range(updates):
        m = agent.pretrain_update(memory.sample(batch_size), margin, td=td)
        losses.append(m["loss"])
        if on_update:
            on_update(k + 1, m["loss"])
    return {"pretrain_updates": updates,
            "pretrain_loss": float(np.mean(losses[-100:])) if losses else float("nan")}


def action_agreement(agent: Agent, demos: Demonstrations, table: np.ndarray | None = None,
                     tolerance: float = 0.25) -> dict[str, float]:
    """How often each greedy control is within `tolerance` of the demonstrated one.

    Returns the share per control (`steer`, `accel`, `brake`), their mean (`mean`) and the
    share of steps where all three agree (`all`). A discrete agent's index is read through
    `table`.
    """
    if not len(demos):
        return {"steer": 0.0, "accel": 0.0, "brake": 0.0, "mean": 0.0, "all": 0.0}
    # stacked 512 at a time: the demonstrations are kept as separate arrays
    picked = np.concatenate([agent.greedy_actions(np.stack(demos.obs[i:i + 512]))
                             for i in range(0, len(demos), 512)])
    acts = (table[picked] if agent.discrete else picked).astype(np.float32)
    close = np.abs(acts - demos.controls) <= tolerance
    per = close.mean(axis=0)
    return {"steer": float(per[0]), "accel": float(per[1]), "brake": float(per[2]),
            "mean": float(per.mean()), "all": float(close.all(axis=1).mean())}


def control_weights(weights: str | Sequence[float], controls: np.ndarray) -> np.ndarray:
    """The cloning loss's per-control weights, mean 1: as given, or "balanced" (1 / each
    control's variance over the demonstrated `controls`, a floor of 1e-4 for one that never
    moves)."""
    if isinstance(weights, str):
        w = 1.0 / np.maximum(np.asarray(controls, np.float64).var(axis=0), 1e-4)
    else:
        w = np.asarray(weights, np.float64)
    return (w / w.mean()).astype(np.float32)


def view_shift_for(vs: ViewShiftConfig | None, demos: Demonstrations) -> ViewShift | None:
    """The configured view shift, its static pixels found on up to 2,000 of the frames."""
    if vs is None or not len(demos):
        return None
    pick = np.linspace(0, len(demos) - 1, min(2000, len(demos))).astype(int)
    static = ViewShift.static_pixels(np.stack([demos.obs[i][-1] for i in pick]))
    return ViewShift(vs.horizon_row, vs.max_offset, vs.max_yaw, vs.steer_per_offset,
                     vs.steer_per_yaw, static)


def cloning_memory(agent: Agent, cfg: TrainConfig, env: Any,
                   demos: Demonstrations | None = None) -> ReplayMemory:
    """The demonstrations as a replay memory; with `bc_weight`, the agent's cloning source.
    `env` gives the observation shape and, with `replay_memory.random_flip`, the mirror map
    of its actions."""
    from .envs.wrappers import mirror_action

    d, obs_shape = cfg.demonstrations, env.observation_space.shape
    if demos is None:
        demos = load_demonstrations(d.dataset, obs_shape, None, d.max_episodes)
    rm = cfg.replay_memory
    if d.steer_only_from:
        demos = demos.pedals_unsupervised(d.steer_only_from)
    memory = demo_memory(demos, obs_shape, cfg.discrete, rm.n_step, cfg.discount_factor,
                         cfg.seed, rm.random_shift,
                         mirror_action(env, cfg.discrete) if rm.random_flip else None,
                         view_shift_for(d.view_shift, demos))
    if d.control_weights is not None:
        agent.bc_control_weights = control_weights(d.control_weights, demos.controls)
    if d.bc_weight:
        size = d.batch_size or cfg.replay_memory.sample_size
        agent.bc_batches = lambda: memory.sample(size)
        agent.bc_weight = d.bc_weight
    return memory


def learn_from_demonstrations(trainer: Trainer) -> None:
    """What a fresh run does with `cfg.demonstrations` before its first env step: pretraining,
    replay seeding, the cloning source; `demonstrations.json` in the run folder says how it went."""
    cfg, d, agent = trainer.cfg, trainer.cfg.demonstrations, trainer.agent
    shape = trainer.env.observation_space.shape
    table = getattr(trainer.env, "table", None) if cfg.discrete else None
    if cfg.discrete and table is None:
        raise ValueError("demonstrations: a discrete agent learns from recorded controls "
                         "only through a (steer, accel, brake) discretization")
    demos = load_demonstrations(d.dataset, shape, table, d.max_episodes)
    report: dict[str, Any] = {"dataset": d.dataset, "transitions": len(demos),
                              "agreement_before": action_agreement(agent, demos, table)}
    memory = cloning_memory(agent, cfg, trainer.env, demos) if d.pretrain_updates or d.bc_weight \
        else None
    if d.pretrain_updates:
        started = time.perf_counter()

        def step(done: int, loss: float) -> None:
            if trainer.progress and (done % 50 == 0 or done == d.pretrain_updates):
                trainer.progress({"kind": "pretrain", "updates": done,
                                  "total": d.pretrain_updates, "loss": loss,
                                  "seconds": time.perf_counter() - started})
        report.update(pretrain(agent, memory, d.pretrain_updates,
                               d.batch_size or cfg.replay_memory.sample_size, d.margin,
                               on_update=step, td=d.pretrain_td))
        report["pretrain_seconds"] = time.perf_counter() - started
        trainer.counters.wall_time += report["pretrain_seconds"]
        report["agreement_after"] = action_agreement(agent, demos, table)
    if d.seed_replay:
        fill_memory(trainer.replay, demos)
    trainer.counters.demo_steps = len(demos)
    atomic_write_text(trainer.run_dir / "demonstrations.json", json.dumps(report, indent=1))
