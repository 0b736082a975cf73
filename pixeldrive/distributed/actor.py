"""An env actor: one env and a copy of the policy in its own process, acting and sending
segments of what it saw to the learner. Plain Python: `learner.ActorPool` makes it a Ray actor.

The actor explores as the one-process trainer does (the agent's own `act(explore=True)`,
random controls before the first update with `strategy.random_start`), with an exploration
stream of its own, and follows the learner's exploration schedule at every weight publish.
Its env is the run's training env (`envs.factory.make_env`), so a screen game would run here
too, on the actor's own private display, once the env factory builds one.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

import numpy as np

from .segments import Segment, SegmentRecorder, episode_info


class EnvActor:
    """Acts in its own env with the newest weights the learner published."""

    def __init__(self, config: dict[str, Any], slot: int, generation: int, workers: int,
                 episode_offset: int, random_start: bool) -> None:
        import torch

        from ..config import validate_config
        from ..envs.factory import make_env
        from ..train import build_agent

        torch.set_num_threads(1)  # one forward pass per step: more threads only contend
        cfg = self.cfg = validate_config(config, "<the learner's config>")
        self.slot, self.generation, self.workers = slot, generation, workers
        torch.manual_seed(cfg.seed * 7919 + slot * 104_729 + generation)
        self.env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
        self.agent = build_agent(cfg, self.env, "cpu",
                                 np.random.default_rng([cfg.seed, 2, slot, generation]))
        self.random_start, self.learner_updates = random_start, 0
        self.action_dtype = np.int64 if cfg.discrete else np.float32
        self.recorder = SegmentRecorder(images=len(self.env.observation_space.shape) == 3)
        self.episode_offset = episode_offset
        self.episodes = -1  # episodes begun
        self.obs: np.ndarray | None = None  # None: the next collect resets
        self.ep_return, self.ep_steps = 0.0, 0
        self._incoming: tuple[dict[str, Any], dict[str, Any], int] | None = None
        self._lock = threading.Lock()  # set_weights runs in another thread than collect

    def pid(self) -> int:
        return os.getpid()

    def set_weights(self, weights: dict[str, Any], exploration: dict[str, Any],
                    updates: int) -> float:
        """Take the learner's policy weights, its exploration schedule (not its noise stream)
        and update count; returns the time.time() they arrived. The actor runs this in a
        thread of its own beside `collect` (the pool's `weights` concurrency group), so new
        weights need not wait for the segments queued before them: they are kept here and
        put in place before the next env step."""
        with self._lock:
            self._incoming = (weights, exploration, int(updates))
        return time.time()

    def _take_weights(self) -> None:
        with self._lock:
            incoming, self._incoming = self._incoming, None
        if incoming is None:
            return
        weights, exploration, self.learner_updates = incoming
        self.agent.policy_module().load_state_dict(weights)
        if "schedule" in exploration:
            state = self.agent.exploration_state()
            state["schedule"] = exploration["schedule"]
            self.agent.load_exploration_state(state)

    def _reset(self) -> None:
        cfg = self.cfg
        self.episodes += 1
        # distinct from every other actor's and from the one-process run's order of resets
        k = self.episode_offset + (self.generation * 10_007 + self.episodes) * self.workers
        self.obs, _ = self.env.reset(seed=cfg.seed * 1_000_003 + k + self.slot)
        self.agent.episode_start()
        self.ep_return, self.ep_steps = 0.0, 0

    def collect(self, steps: int) -> Segment:
        """Up to `steps` transitions, fewer where the episode ends first."""
        if self.obs is None:
            self._reset()
        agent, rec, first_step = self.agent, self.recorder, self.ep_steps
        rec.start(self.obs)
        obs, term, trunc, info = self.obs, False, False, {}
        while len(rec) < steps:
            self._take_weights()
            action = (agent.random_action() if self.random_start and self.learner_updates == 0
                      else agent.act(obs, explore=True))
            obs, reward, term, trunc, info = self.env.step(action)
            self.ep_steps += 1
            trunc = bool(trunc or self.ep_steps >= self.cfg.num_max_steps)
            rec.add(action, float(reward), obs)
            self.ep_return += float(reward)
            agent.observe_step(term or trunc)
            if term or trunc:
                break
        done = term or trunc
        end = ({"return": self.ep_return, "steps": self.ep_steps, "info": episode_info(info)}
               if done else None)
        self.obs = None if done else obs
        return rec.take(self.slot, self.generation, self.episodes, first_step, term, trunc,
                        end, self.action_dtype)

    def close(self) -> None:
        self.env.close()
