"""The learner: the one-process `Trainer` with its env steps coming from Ray actors.

It owns what the one-process run owns (replay memory, agent and optimizers, counters, run
folder, checkpoints, evaluations, report) and runs the same bookkeeping per transition
(`Trainer._after_step`: an update every `training_interval` transitions, so the
update-to-data ratio is the one-process run's), only the transitions arrive in segments from
`distributed.workers` actors. It takes whichever segment is ready first (`ray.wait`), so a
slow actor never holds it up; an actor that dies is replaced and its unfinished episode is
not counted (the transitions already stored stay: they are real). Each actor has at most
`INFLIGHT` segments asked of it, so actors wait for a learner that falls behind.

Evaluations run in the driver, as in the one-process run; the actors idle meanwhile.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..config import TrainConfig
from ..stopping import StopFlag
from ..train import Trainer
from . import require_ray
from .actor import EnvActor
from .segments import Segment

INFLIGHT = 2  # segments asked of each actor at once: it starts the next while one travels
MAX_RESTARTS_IN_A_ROW = 3  # deaths of one slot with no segment between: the env is broken
OBJECT_STORE_BYTES = 512 * 2**20  # local runs: segments are ~1 MB, a publish 1-15 MB


def connect(address: str | None, workers: int) -> bool:
    """Start a local Ray (CPUs: one per actor; the learner is the driver) or join the
    cluster at `address`; returns whether this call started it (and so shuts it down)."""
    ray = require_ray()
    if ray.is_initialized():
        return False
    if address:
        ray.init(address=address, logging_level="WARNING", configure_logging=True)
    else:
        ray.init(num_cpus=workers, include_dashboard=False, logging_level="WARNING",
                 object_store_memory=OBJECT_STORE_BYTES)
    return True


class ActorPool:
    """N actor slots: their Ray actors, the segments asked of them, their replacement."""

    def __init__(self, cfg: TrainConfig, workers: int, random_start: bool,
                 episode_offset: int) -> None:
        self.ray = ray = require_ray()
        # set_weights runs in a thread of its own beside collect (EnvActor keeps them apart);
        # collects run one at a time, in the order asked
        self.remote = ray.remote(num_cpus=1, max_restarts=0,
                                 concurrency_groups={"weights": 1})(EnvActor)
        self.cfg, self.workers = cfg, workers
        self.args = (cfg.model_dump(mode="json"), workers, episode_offset, random_start)
        self.handles: list[Any] = [None] * workers
        self.generation = [0] * workers
        self.deaths_in_a_row = [0] * workers
        self.restarts = 0
        self.pending: dict[Any, tuple[int, int]] = {}  # segment ref → (slot, generation)
        self._publish: tuple[Any, dict, int] | None = None  # the newest weights ref, ...
        self.published_updates = -1
        self._acks: dict[Any, float] = {}  # set_weights ref → time.time() of the publish
        self.publish_latencies: list[float] = []  # seconds from publish to weights in place
        self.publish_seconds: list[float] = []  # the learner's own time per publish
        self.weight_bytes = 0  # of one publish
        self.bytes_received = self.transitions_received = 0

    def _spawn(self, slot: int) -> None:
        config, workers, offset, random_start = self.args
        self.handles[slot] = self.remote.remote(config, slot, self.generation[slot], workers,
                                                offset, random_start)

    def start(self, weights: dict[str, Any], exploration: dict[str, Any], updates: int) -> None:
        """Start every actor and wait until each has built its env and agent."""
        for slot in range(self.workers):
            self._spawn(slot)
        try:
            self.ray.get([h.pid.remote() for h in self.handles])
        except self.ray.exceptions.RayError as exc:
            self.close()
            first = next((line for line in str(exc).splitlines() if "Error" in line), str(exc))
            raise RuntimeError(f"the env actors did not start: {first.strip()}") from None
        self.publish(weights, exploration, updates)
        for slot in range(self.workers):
            self._ask(slot, INFLIGHT)

    def _ask(self, slot: int, n: int = 1) -> None:
        for _ in range(n):
            ref = self.handles[slot].collect.remote(self.cfg.distributed.segment_steps)
            self.pending[ref] = (slot, self.generation[slot])

    def publish(self, weights: dict[str, Any], exploration: dict[str, Any],
                updates: int) -> None:
        """Send the policy's weights to every actor: one object in the store, a reference to
        it for each; the exploration schedule and update count go with them."""
        started = time.perf_counter()
        self.weight_bytes = sum(v.numel() * v.element_size() for v in weights.values())
        self._publish = (self.ray.put(weights), exploration, updates)
        self.published_updates = updates
        self._send(range(self.workers))
        self.publish_seconds.append(time.perf_counter() - started)

    def _send(self, slots) -> None:
        ref, exploration, updates = self._publish
        now = time.time()
        for slot in slots:
            send = self.handles[slot].set_weights.options(concurrency_group="weights")
            self._acks[send.remote(ref, exploration, updates)] = now

    def _note_acks(self) -> None:
        if not self._acks:
            return
        ready, _ = self.ray.wait(list(self._acks), num_returns=len(self._acks), timeout=0)
        for ref in ready:
            published = self._acks.pop(ref)
            try:
                self.publish_latencies.append(self.ray.get(ref) - published)
            except self.ray.exceptions.RayActorError:
                pass  # the actor died: its replacement gets the weights anew

    def next_segment(self, timeout: float) -> Segment | None:
        """The first segment any actor has ready, or None after `timeout` seconds or where
        an actor died (it is replaced, its unfinished episode dropped)."""
        self._note_acks()
        ready, _ = self.ray.wait(list(self.pending), num_returns=1, timeout=timeout)
        if not ready:
            return None
        slot, generation = self.pending.pop(ready[0])
        try:
            segment = self.ray.get(ready[0])
        except self.ray.exceptions.RayActorError:
            if generation == self.generation[slot]:
                self._replace(slot)
            return None
        except self.ray.exceptions.RayTaskError as exc:  # a bug or a broken env, not a death
            cause = exc.cause
            raise RuntimeError(f"env actor {slot}: {type(cause).__name__}: {cause}") from None
        if generation != self.generation[slot]:
            return None  # the dead actor's last segment: its episode is not counted
        self.deaths_in_a_row[slot] = 0
        self._ask(slot)
        self.bytes_received += segment.nbytes
        self.transitions_received += len(segment)
        return segment

    def _replace(self, slot: int) -> None:
        self.deaths_in_a_row[slot] += 1
        if self.deaths_in_a_row[slot] > MAX_RESTARTS_IN_A_ROW:
            raise RuntimeError(f"env actor {slot} died {self.deaths_in_a_row[slot]} times in a "
                               "row without sending a segment; see the Ray worker logs "
                               "(/tmp/ray/session_latest/logs)")
        self.ray.kill(self.handles[slot])
        self.generation[slot] += 1
        self.restarts += 1
        self._spawn(slot)
        self._send([slot])  # the newest weights
        self._ask(slot, INFLIGHT)

    def kill(self, slot: int) -> None:
        """Kill the actor of `slot` as a crash would (for tests and drills)."""
        self.ray.kill(self.handles[slot], no_restart=True)

    def close(self) -> None:
        for handle in self.handles:
            if handle is not None:
                self.ray.kill(handle)
        self.pending.clear()
        self._acks.clear()


class DistributedTrainer(Trainer):
    """`Trainer` with `cfg.distributed.workers` Ray actors stepping the envs; same run folder,
    checkpoints, resume, stop and report. `address`: a Ray cluster to join (default: local)."""

    def __init__(self, cfg: TrainConfig, run_dir: Path, resume: bool = False,
                 progress: Callable[[dict[str, Any]], None] | None = None,
                 address: str | None = None) -> None:
        require_ray()  # before a run folder is made
        super().__init__(cfg, run_dir, resume, progress)
        self.address = address
        self.pool: ActorPool | None = None
        self._continues: tuple[int, int, int, int] | None = None  # the stream the replay is in

    def _weights(self) -> dict[str, Any]:
        return {k: v.detach().cpu() for k, v in self.agent.policy_module().state_dict().items()}

    def _publish_due(self) -> bool:
        published, updates = self.pool.published_updates, self.counters.updates
        # the first update ends random_start: publish it at once
        return updates - published >= self.cfg.distributed.publish_interval or (
            published == 0 < updates)

    def _train(self) -> dict[str, Any]:
        cfg, c = self.cfg, self.counters
        random_start = self._begin_session()
        started = connect(self.address, cfg.distributed.workers)
        try:
            self.pool = ActorPool(cfg, cfg.distributed.workers, random_start, c.episodes)
            self.pool.start(self._weights(), self.agent.exploration_state(), c.updates)
            with StopFlag() as stop:
                try:
                    while self._done() is None and not stop.requested:
                        segment = self.pool.next_segment(timeout=0.5)
                        if segment is not None and self._learn(segment, stop):
                            break
                        if self._publish_due():
                            self.pool.publish(self._weights(), self.agent.exploration_state(),
                                              c.updates)
                        c.wall_time = self.elapsed()
                finally:
                    self.pool.close()
                    self._finish(stop)
        finally:
            if started:
                require_ray().shutdown()
        return self._result()

    def _learn(self, segment: Segment, stop: StopFlag) -> bool:
        """Store a segment's transitions and do the bookkeeping of each (updates included);
        True when the run stops."""
        key = (segment.actor, segment.generation, segment.episode)
        if self._continues != (*key, segment.first_step):
            self.replay.end_episode()  # another actor's stream: a new stretch of frames
        for obs, action, reward, next_obs, term, trunc in segment.transitions():
            self.replay.add(obs, action, reward, next_obs, term, trunc)
            if self._after_step(term or trunc, stop):
                return True
        end = segment.episode_end
        self._continues = None if end else (*key, segment.first_step + len(segment))
        if end:
            self.counters.wall_time = self.elapsed()
            self._episode_done(end["return"], end["steps"], end["steps"], end["info"], stop)
        return self._done() is not None

    def throughput(self) -> dict[str, Any]:
        """What crossed the wire this session: bytes per transition, weight publishes (the
        learner's time for each, and from publish to the weights in place in an actor)."""
        pool = self.pool
        if pool is None:
            return {"bytes_per_transition": None, "publishes": 0, "actor_restarts": 0}

        def median(values: list[float]) -> float | None:
            return sorted(values)[len(values) // 2] if values else None
        lat = pool.publish_latencies
        return {"bytes_per_transition": pool.bytes_received / max(pool.transitions_received, 1),
                "transitions": pool.transitions_received, "publishes": len(pool.publish_seconds),
                "actor_restarts": pool.restarts, "weight_bytes": pool.weight_bytes,
                "publish_learner_s_median": median(pool.publish_seconds),
                "publish_latency_s_median": median(lat),
                "publish_latency_s_max": max(lat) if lat else None}
