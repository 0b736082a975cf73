"""The training loop shared by every algorithm, and the run folder it leaves behind.

    runs/<name>/
        config.yaml           the resolved config (every field)
        episodes.jsonl        one line per episode
        evals.jsonl           one line per evaluation on the held-out tracks
        checkpoints/          step-XXXXXXXXX folders, `latest` and `best` (the best evaluation's)
        report.json, report.png
        events.out.tfevents.*  TensorBoard scalars keyed by env steps (pixeldrive.scalars)

Stopping: the step or episode budget, the target score (mean return of the last 100
episodes), Ctrl-C or SIGTERM (the first one finishes the step, writes a checkpoint and the
report, then exits; a second Ctrl-C aborts at once). `resume` continues from the latest
checkpoint: counters, weights, optimizer states, exploration schedule and noise, RNG states.
The replay memory is not saved; after a resume it refills for `start_training_at` steps
before updates start again, with the restored policy and exploration acting.
"""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .agents import Agent, make_agent
from .agents.replay import ReplayMemory
from .checkpoint import (
    CheckpointError,
    load_modules,
    load_optimizers,
    mark_best,
    prune_checkpoints,
    read_meta,
    remove_stale_temporaries,
    resolve_checkpoint,
    save_checkpoint,
)
from .config import TrainConfig, check_device, dump_config
from .demos import cloning_memory, learn_from_demonstrations
from .envs.factory import action_bounds, make_env
from .envs.wrappers import mirror_action
from .evaluate import EVAL_SEED, eval_rank, evaluate
from .fileio import atomic_write_text, truncate_jsonl
from .run_folder import discard_failed_run, load_run_config  # noqa: F401  (callers import it here)
from .scalars import ScalarLogger
from .sim.seeds import parse_seed_list
from .stopping import StopFlag
from .track_sets import check_not_test

SCALAR_INTERVAL = 1000  # env steps between two writes of the update scalars (and at episode ends)


@dataclass
class Counters:
    steps: int = 0
    episodes: int = 0
    updates: int = 0
    wall_time: float = 0.0  # seconds of the run, evaluations included, summed over sessions
    eval_time: float = 0.0  # the part of wall_time spent in evaluations
    best_mean100: float = float("-inf")
    best_eval: list[float] | None = None  # `eval_rank` of `best`
    returns: list[float] = field(default_factory=list)  # the last episode returns (a window)
    demo_steps: int = 0  # demonstrated transitions learned from (not env steps)
    stop_reason: str | None = None
    # where the mean of the last target_window returns first reached target_score
    converged: dict[str, int] | None = None


def build_agent(cfg: TrainConfig, env, device: str,
                rng: np.random.Generator | None = None) -> Agent:
    """The agent of `cfg` for `env`'s spaces, exploring with `rng` (default: the run's own)."""
    n_actions = int(env.action_space.n) if cfg.discrete else None
    return make_agent(cfg, env.observation_space.shape, n_actions, device,
                      rng if rng is not None else np.random.default_rng([cfg.seed, 1]),
                      None if cfg.discrete else action_bounds(env.action_space))


class Trainer:
    """Runs one training run in `run_dir`; see the module docstring for the layout."""

    def __init__(self, cfg: TrainConfig, run_dir: Path, resume: bool = False,
                 progress: Callable[[dict[str, Any]], None] | None = None,
                 report: bool = True) -> None:
        self.cfg, self.run_dir = cfg, Path(run_dir)
        self.report = report  # report.json/png at the end (a tuning trial needs neither)
        self.progress = progress
        torch.manual_seed(cfg.seed)
        if cfg.num_threads:
            torch.set_num_threads(cfg.num_threads)
        self.device = check_device(cfg.device, "device")
        self.env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
        self.agent = build_agent(cfg, self.env, self.device)
        rm = cfg.replay_memory
        space = self.env.action_space
        self.replay = ReplayMemory(
            rm.memory_size, self.env.observation_space.shape,
            action_shape=() if cfg.discrete else space.shape,
            action_dtype=np.int64 if cfg.discrete else np.float32, mode=rm.mode,
            seed=cfg.seed, n_step=rm.n_step, gamma=cfg.discount_factor,
            random_shift=rm.random_shift,
            mirror_action=mirror_action(self.env, cfg.discrete) if rm.random_flip else None)
        self.counters = Counters()
        self._session_start: float | None = None  # set while train() runs
        self._wall_at_start = 0.0
        self.last_eval: dict[str, Any] | None = None
        self._best_pending = False  # the last evaluation is the best: the next save marks it
        self.start_training_at = cfg.start_training_at
        self.losses: deque[float] = deque(maxlen=100)
        self.ckpt_dir = self.run_dir / "checkpoints"
        self.scalars = ScalarLogger(self.run_dir, tensorboard=False)  # the real one in train()
        self._resumed = resume
        self._made_dir = not self.run_dir.exists()
        # a save killed half-way leaves its temporary folder (tens of MB): gone at the next start
        remove_stale_temporaries(self.ckpt_dir)
        if resume:
            self._restore()
            # a budget or device given at resume is the run's config from now on
            atomic_write_text(self.run_dir / "config.yaml", dump_config(cfg))
            if cfg.demonstrations is not None and cfg.demonstrations.bc_weight:
                cloning_memory(self.agent, self.cfg, self.env)  # the cloning source is not in the checkpoint
        else:
            if (self.run_dir / "config.yaml").exists():
                raise FileExistsError(f"{self.run_dir} already holds a run; use --resume to "
                                      "continue it or choose another --run-dir")
            self.run_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_text(self.run_dir / "config.yaml", dump_config(cfg))
            if cfg.demonstrations is not None:
                try:
                    learn_from_demonstrations(self)
                except BaseException:
                    self._discard_failed_start()
                    raise
        self.eval_seeds = parse_seed_list(cfg.env.eval_track_seeds)

    # -- checkpoints ------------------------------------------------------------------------
    def save(self) -> Path:
        c = self.counters
        meta = {
            "config": self.cfg.model_dump(mode="json"),
            "obs_shape": list(self.env.observation_space.shape),
            "n_actions": int(self.env.action_space.n) if self.cfg.discrete else None,
            "action_bounds": getattr(self.agent, "action_bounds", None),
            "counters": {"steps": c.steps, "episodes": c.episodes, "updates": c.updates,
                         "wall_time": c.wall_time, "eval_time": c.eval_time,
                         "best_mean100": c.best_mean100, "best_eval": c.best_eval,
                         "returns": c.returns[-self._window:], "demo_steps": c.demo_steps,
                         "converged": c.converged},
            "agent_updates": self.agent.updates,
            "exploration": self.agent.exploration_state(),
            "rng": {"replay": self.replay._rng.bit_generator.state},
            "last_eval": self.last_eval,
        }
        ckpt = save_checkpoint(self.ckpt_dir, f"step-{c.steps:09d}", self.agent.modules(),
                               self.agent.optimizers(), meta)
        if self._best_pending:
            mark_best(self.ckpt_dir, ckpt.name)
            self._best_pending = False
        if self.cfg.keep_checkpoints is not None:
            prune_checkpoints(self.ckpt_dir, self.cfg.keep_checkpoints)
        return ckpt

    def _restore(self) -> None:
        ckpt = resolve_checkpoint(self.run_dir)
        meta = read_meta(ckpt)
        if meta.get("policy_only"):
            raise CheckpointError(f"{ckpt} is an exported policy: it cannot be resumed (it has "
                                  "no critic or optimizer state); resume the run it came from")
        load_modules(ckpt, self.agent.modules(), meta)
        try:
            self._restore_state(ckpt, meta)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
            raise CheckpointError(f"{ckpt / 'meta.json'}: the training state is incomplete or "
                                  f"damaged ({type(exc).__name__}: {exc}); resume from an "
                                  "earlier checkpoint") from None

    def _restore_state(self, ckpt: Path, meta: dict[str, Any]) -> None:
        load_optimizers(ckpt, self.agent.optimizers(), meta)
        self.agent.load_exploration_state(meta["exploration"])
        self.agent.updates = int(meta["agent_updates"])
        self.replay._rng.bit_generator.state = meta["rng"]["replay"]
        c = meta["counters"]
        self.counters = Counters(steps=c["steps"], episodes=c["episodes"],
                                 updates=c["updates"], wall_time=c["wall_time"],
                                 eval_time=c.get("eval_time", 0.0),
                                 best_mean100=c["best_mean100"], best_eval=c.get("best_eval"),
                                 returns=list(c["returns"]),
                                 demo_steps=c.get("demo_steps", 0),
                                 converged=c.get("converged"))
        self.last_eval = meta.get("last_eval")
        self.start_training_at = self.counters.steps + self.cfg.start_training_at
        episodes, steps = self.counters.episodes, self.counters.steps
        truncate_jsonl(self.run_dir / "episodes.jsonl", lambda r: r["episode"] < episodes)
        truncate_jsonl(self.run_dir / "evals.jsonl", lambda r: r["steps"] <= steps)

    # -- logging ----------------------------------------------------------------------------
    def _log(self, name: str, row: dict[str, Any]) -> None:
        with open(self.run_dir / name, "a") as f:
            f.write(json.dumps(row) + "\n")

    def run_eval(self) -> dict[str, Any]:
        cfg, c = self.cfg, self.counters
        started, train_time = time.perf_counter(), self.elapsed() - c.eval_time
        if cfg.env.source == "sim":  # what ranks `best` must never be the reported tracks
            check_not_test(self.eval_seeds, "evaluated on while training (it chooses `best`)")
        env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps, evaluation=True)
        self.agent.train_mode(False)

        def show(i: int, row: dict[str, Any]) -> None:  # evaluations take minutes: say so
            if self.progress:
                self.progress({"kind": "evaluating", "done": i + 1,
                               "total": cfg.evaluation_samples, "steps": c.steps,
                               "total_steps": cfg.total_steps})
        try:
            result = evaluate(env, self.agent.greedy(),
                              cfg.evaluation_samples,
                              self.eval_seeds if cfg.env.source == "sim" else None,
                              seed=EVAL_SEED, difficulty=cfg.env.difficulty,
                              action_repeat=cfg.env.action_repeat, on_episode=show)
        finally:
            self.agent.train_mode(True)
            env.close()
        seconds = time.perf_counter() - started
        c.eval_time += seconds
        summary = {k: v for k, v in result.items() if k != "per_episode"}
        self.last_eval = {"steps": c.steps, "updates": c.updates, "train_time": train_time,
                          "eval_seconds": seconds, **summary}
        self._log("evals.jsonl", {**self.last_eval, "per_episode": result["per_episode"]})
        self.scalars.evaluation(self.last_eval)
        return self.last_eval

    def _note_best(self) -> None:
        """If the last evaluation beats the best one so far, it becomes the best, and the
        checkpoint saved next (at this step) is marked `best`."""
        e = self.last_eval
        if not e or not e.get("episodes"):
            return
        score, best = eval_rank(e), self.counters.best_eval
        if best is not None and len(best) == 2:  # (laps, return): a run ranked before speed
            better = [score[0], score[2]] > best
        else:
            better = best is None or score > best
        if better:
            self.counters.best_eval = score
            self._best_pending = True

    # -- the loop ---------------------------------------------------------------------------
    def elapsed(self) -> float:
        """Seconds of the run so far (pretraining and evaluations included), over sessions."""
        if self._session_start is None:
            return self.counters.wall_time
        return self._wall_at_start + time.perf_counter() - self._session_start

    def _done(self) -> str | None:
        c, cfg = self.counters, self.cfg
        if c.steps >= cfg.total_steps:
            return "total_steps"
        if c.episodes >= cfg.num_episodes:
            return "num_episodes"
        if c.converged is not None:
            return "target_score"
        return None

    def _discard_failed_start(self) -> None:
        if not self._resumed:
            discard_failed_run(self.run_dir, self._made_dir)

    def train(self) -> dict[str, Any]:
        """Run until a stop; a fresh run that fails before its first checkpoint is removed
        (see `_discard_failed_start`), so the same command can simply be run again."""
        try:
            return self._train()
        except BaseException:
            self._discard_failed_start()
            raise

    def _train(self) -> dict[str, Any]:
        cfg, c, agent, replay = self.cfg, self.counters, self.agent, self.replay
        random_start = self._begin_session()
        with StopFlag() as stop:
            try:
                while self._done() is None and not stop.requested:
                    obs, info = self.env.reset(seed=cfg.seed * 1_000_003 + c.episodes)
                    agent.episode_start()
                    ep_return, ep_steps, ep_start, done = 0.0, 0, c.steps, False
                    while not done:
                        action = (agent.random_action() if random_start and c.updates == 0
                                  else agent.act(obs, explore=True))
                        next_obs, reward, term, trunc, info = self.env.step(action)
                        ep_steps += 1
                        trunc = trunc or ep_steps >= cfg.num_max_steps
                        replay.add(obs, action, reward, next_obs, term, trunc)
                        obs, done = next_obs, term or trunc
                        ep_return += float(reward)
                        if self._after_step(done, stop):
                            break
                    c.wall_time = self.elapsed()
                    if done:  # an episode cut short by a stop request is not counted
                        self._episode_done(ep_return, ep_steps, c.steps - ep_start, info, stop)
            finally:
                self._finish(stop)
        return self._result()

    # -- the parts of a session every loop shares (pixeldrive.distributed's learner too) -----
    def _begin_session(self) -> bool:
        """Start the session's clock, scalars, evaluations; True: act at random first."""
        cfg, c = self.cfg, self.counters
        self._next_eval = (c.steps // cfg.eval_interval + 1) * cfg.eval_interval \
            if cfg.eval_interval else None
        self._session_start = time.perf_counter()
        self._wall_at_start, self._steps_at_start = c.wall_time, c.steps
        self._anneal = any(o.final_learning_rate is not None for o in cfg.optimizers().values())
        self.scalars = ScalarLogger(self.run_dir, cfg.tensorboard, cfg.wandb,
                                    cfg.model_dump(mode="json"), resume_step=c.steps or None)
        # (DDPG/TD3 only: the config refuses it elsewhere) until the first update, unless the
        # policy was pretrained on demonstrations; a resumed run has updates and acts on
        d = cfg.demonstrations
        return cfg.strategy.random_start and not (d and d.pretrain_updates)

    def _after_step(self, done: bool, stop: StopFlag) -> bool:
        """The bookkeeping of an env step in the replay (counters, its update, scalars,
        evaluations, progress, a new best's save); True when the run stops at it."""
        cfg, c, agent, rm = self.cfg, self.counters, self.agent, self.cfg.replay_memory
        c.steps += 1
        agent.observe_step(done)
        if (c.steps >= self.start_training_at and c.steps % cfg.training_interval == 0
                and len(self.replay) >= (1 if rm.mode == "online" else rm.sample_size)):
            if self._anneal:
                agent.anneal_learning_rates(c.steps, cfg.start_training_at)
            m = agent.update(self.replay.sample(rm.sample_size))
            c.updates += 1
            self.losses.append(m.get("loss", m.get("critic_loss", 0.0)))
            self.scalars.update(m)
        if c.steps % SCALAR_INTERVAL == 0:
            self.scalars.write_updates(c.steps, c.updates, agent)
        if self._next_eval is not None and c.steps >= self._next_eval:
            self.run_eval()
            self._note_best()
            self._next_eval += cfg.eval_interval
        if self.progress and c.steps % 250 == 0:
            self._tick(self._session_start, c.steps - self._steps_at_start)
        if stop.requested or c.steps >= cfg.total_steps:
            return True  # the final save marks a pending best
        if self._best_pending and not done:  # (at an episode's end: _episode_done)
            self.save()
        return False

    def _episode_done(self, ep_return: float, ep_steps: int, steps: int, info: dict,
                      stop: StopFlag) -> None:
        self._end_episode(ep_return, ep_steps, steps, info)
        # one save for a best and a snapshot at one step; at the run's end, _finish's save
        if (self._best_pending or self.counters.episodes % self.cfg.snapshot_interval == 0) \
                and not (self._done() or stop.requested):
            self.save()

    def _finish(self, stop: StopFlag) -> None:
        """Every session's end: the last evaluation (unless due to a signal), save, report."""
        cfg, c = self.cfg, self.counters
        c.stop_reason = stop.requested or self._done() or "interrupted"
        evaluated = self.last_eval is not None and self.last_eval["steps"] == c.steps
        if (cfg.eval_interval == 0 or not evaluated) and not stop.requested \
                and cfg.evaluation_samples:
            self.run_eval()
            self._note_best()
        c.wall_time = self.elapsed()
        self.save()
        self.scalars.close()
        if self.report:
            from .report import write_report
            write_report(self.run_dir)

    def _result(self) -> dict[str, Any]:
        c = self.counters
        return {k: getattr(c, k) for k in ("stop_reason", "steps", "episodes", "updates",
                                           "wall_time", "eval_time", "converged")} | {
            "last_eval": self.last_eval}

    @property
    def _window(self) -> int:
        """Episode returns kept: the last 100 (mean100) or the stopping rule's window."""
        return max(100, self.cfg.target_window)

    def _end_episode(self, ep_return: float, ep_steps: int, steps: int, info: dict) -> None:
        c, cfg = self.counters, self.cfg
        c.returns = (c.returns + [ep_return])[-self._window:]
        mean100 = float(np.mean(c.returns[-100:]))
        c.best_mean100 = max(c.best_mean100, mean100)
        window = c.returns[-cfg.target_window:]
        if (cfg.target_score is not None and c.converged is None
                and len(window) >= cfg.target_window
                and float(np.mean(window)) >= cfg.target_score):
            # counted with this episode: the seed's "episodes until convergence"
            c.converged = {"episodes": c.episodes + 1, "steps": c.steps}
        row = {"episode": c.episodes, "steps": c.steps, "episode_steps": ep_steps,
               "return": ep_return, "mean100": mean100,
               "mean_window": float(np.mean(window)),
               "exploration": self.agent.exploration_value,
               "progress": info.get("laps_done"), "track_seed": info.get("track_seed"),
               "termination": info.get("termination"), "updates": c.updates,
               "loss": float(np.mean(self.losses)) if self.losses else None,
               "wall_time": c.wall_time}
        c.episodes += 1
        self._log("episodes.jsonl", row)
        self.scalars.episode(row)
        self.scalars.write_updates(c.steps, c.updates, self.agent)
        if self.progress:
            self.progress({"kind": "episode", **row, "last_eval": self.last_eval,
                           "total_steps": self.cfg.total_steps})

    def _tick(self, session_start: float, session_steps: int) -> None:
        c = self.counters
        rate = session_steps / max(time.perf_counter() - session_start, 1e-9)
        self.progress({"kind": "tick", "steps": c.steps, "total_steps": self.cfg.total_steps,
                       "steps_per_s": rate, "episodes": c.episodes, "updates": c.updates,
                       "exploration": self.agent.exploration_value,
                       "mean100": float(np.mean(c.returns)) if c.returns else None,
                       "last_eval": self.last_eval})
