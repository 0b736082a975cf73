"""Replay memory for the off-policy agents (DQN, DDPG, TD3).

Three modes, named as in the training language:

* ``buffer``: uniform replay over the stored transitions.
* ``online``: no memory; the minibatch is the last transition alone.
* ``combined``: combined experience replay (Zhang & Sutton, 2017); the last transition is always
  in the minibatch and the rest is drawn uniformly.

Image observations are stacks of frames, shape (stack, H, W), oldest first. Consecutive stacks
share stack - 1 frames, so storing obs and next_obs whole would cost 2 * stack frames per
transition. Instead every frame is stored once, in a ring of frames, and the stacks are rebuilt
when sampling.

Frame padding convention: at reset the env returns its first frame repeated ``stack`` times, and
every step pushes one new frame, so the observation k steps into an episode is
``[f[max(k - stack + 1, 0)], ..., f[k]]``. The memory rebuilds exactly that by clamping frame
indices to the episode's first frame: a stack never holds a frame of an earlier episode. Under
this convention a reset costs one stored frame. A reset stack padded otherwise (zeros, say) is
stored minus its leading repeats and rebuilt exactly as well, at the cost of a few more frames.

Vector observations, shape (D,), are stored as they are, obs and next_obs each.

``state_dict()`` holds numpy arrays only (0-d arrays for counters), so a memory can be saved with
``np.savez`` or safetensors and resumed without pickle.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

from .augment import ViewShift, mirror_half, shift_stacks
from .batch import Batch

Mode = Literal["buffer", "online", "combined"]
MODES: tuple[str, ...] = ("buffer", "online", "combined")


class ReplayMemory:
    """Transitions of one env, sampled as minibatches.

    ``add`` is called once per env step with the observations exactly as the env gave them. An
    episode ends with ``terminated`` or ``truncated``; only ``terminated`` removes the bootstrap,
    truncation only stops stacks and n-step sums from crossing into the next episode.

    ``len()`` counts the transitions that can be sampled. With image observations the ring of
    frames holds ``frame_capacity`` frames (default: ``capacity`` plus 1/64), and each episode
    takes one frame more than its transitions, so with many very short episodes ``len()`` stays
    below ``capacity``: the oldest transitions are dropped once their frames are overwritten.
    In ``online`` mode ``capacity`` is ignored and only the last transition is kept.
    """

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...],
        action_shape: tuple[int, ...] = (),
        action_dtype: DTypeLike = np.int64,
        mode: Mode = "buffer",
        stack: int | None = None,
        seed: int | None = None,
        *,
        obs_dtype: DTypeLike | None = None,
        n_step: int = 1,
        gamma: float = 0.99,
        frame_capacity: int | None = None,
        random_shift: int = 0,
        mirror_action: Callable[[np.ndarray], np.ndarray] | None = None,
        view_shift: ViewShift | None = None,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1, got {capacity}")
        if n_step < 1:
            raise ValueError(f"n_step must be at least 1, got {n_step}")
        if mode == "online" and n_step != 1:
            raise ValueError("online mode keeps one transition, so n_step must be 1")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        self.mode = mode
        self.obs_shape = tuple(int(d) for d in obs_shape)
        self.action_shape = tuple(int(d) for d in action_shape)
        self.n_step = n_step
        self.gamma = float(gamma)
        self.images = len(self.obs_shape) == 3
        self.capacity = 1 if mode == "online" else int(capacity)
        self._rng = np.random.default_rng(seed)
        if random_shift < 0 or (random_shift and len(self.obs_shape) != 3):
            raise ValueError(f"random_shift must be ≥ 0 pixels and needs image observations, "
                             f"got {random_shift} for observations of shape {self.obs_shape}")
        self.random_shift = int(random_shift)
        if mirror_action is not None and len(self.obs_shape) != 3:
            raise ValueError(f"mirroring flips image pixels, observations of shape "
                             f"{self.obs_shape} are not images")
        self.mirror_action = mirror_action
        if view_shift is not None and (len(self.obs_shape) != 3 or self.action_shape != (3,)):
            raise ValueError("view shifts move image pixels and correct a continuous steer; "
                             f"observations {self.obs_shape}, actions {self.action_shape}")
        self.view_shift = view_shift
        # its own stream: shifting leaves the sampled indices as they would be without it
        self._shift_rng = np.random.default_rng(None if seed is None else seed + 7919)

        if self.images:
            if stack is not None and stack != self.obs_shape[0]:
                raise ValueError(
                    f"stack={stack} but obs_shape {self.obs_shape} stacks {self.obs_shape[0]}"
                )
            self.stack = self.obs_shape[0]
            # The first transition of an episode needs stack + 1 frames: the most ever needed.
            needed = self.stack + 1
            if mode == "online":
                default_frames = needed
            else:
                default_frames = self.capacity + max(needed, -(-self.capacity // 64))
            self.frame_capacity = default_frames if frame_capacity is None else int(frame_capacity)
            if self.frame_capacity < needed:
                raise ValueError(f"frame_capacity must be at least stack + 1 = {needed}")
            self._frames = np.zeros(
                (self.frame_capacity, *self.obs_shape[1:]), dtype=obs_dtype or np.uint8
            )
            self._stack_offsets = np.arange(1 - self.stack, 1, dtype=np.int64)
        else:
            if stack is not None:
                raise ValueError("stack applies to image observations of shape (stack, H, W) only")
            self.stack = 0
            self.frame_capacity = 0
            obs_dtype = obs_dtype or np.float32
            self._obs = np.zeros((self.capacity, *self.obs_shape), dtype=obs_dtype)
            self._next_obs = np.zeros((self.capacity, *self.obs_shape), dtype=obs_dtype)

        cap = self.capacity
        self._actions = np.zeros((cap, *self.action_shape), dtype=action_dtype)
        self._rewards = np.zeros(cap, dtype=np.float32)
        self._terminated = np.zeros(cap, dtype=bool)
        self._episode = np.zeros(cap, dtype=np.int64)
        if self.images:
            # Global indices (counting every frame ever stored) of the newest frame of next_obs
            # and of the episode's first frame; slot = global index % frame_capacity.
            self._frame = np.zeros(cap, dtype=np.int64)
            self._first_frame = np.zeros(cap, dtype=np.int64)

        self._added = 0  # transitions ever added
        self._oldest = 0  # global index of the oldest transition that can be sampled
        self._frames_added = 0
        self._episodes = 0  # episodes started; the current episode's id is _episodes - 1
        self._open = False  # whether the next add continues the current episode
        self._episode_first_frame = 0

    def __len__(self) -> int:
        return self._added - self._oldest

    def _arrays(self) -> dict[str, np.ndarray]:
        arrays = {
            "actions": self._actions,
            "rewards": self._rewards,
            "terminated": self._terminated,
            "episode": self._episode,
        }
        if self.images:
            arrays.update(frames=self._frames, frame=self._frame, first_frame=self._first_frame)
        else:
            arrays.update(obs=self._obs, next_obs=self._next_obs)
        return arrays

    @property
    def nbytes(self) -> int:
        """Bytes held by the storage arrays (allocated in full at construction)."""
        return sum(array.nbytes for array in self._arrays().values())

    def bytes_per_transition(self) -> float:
        return self.nbytes / self.capacity

    # -- adding -----------------------------------------------------------------------------

    def _push_frame(self, frame: np.ndarray) -> None:
        self._frames[self._frames_added % self.frame_capacity] = frame
        self._frames_added += 1

    def _start_episode_frames(self, obs: np.ndarray) -> None:
        # Store the reset stack minus its leading repeats: the clamp to the first frame
        # rebuilds them, so under the padding convention this is a single frame.
        repeats = 1
        while repeats < self.stack and np.array_equal(obs[repeats], obs[0]):
            repeats += 1
        self._episode_first_frame = self._frames_added
        for frame in obs[repeats - 1 :]:
            self._push_frame(frame)

    def add(
        self,
        obs: ArrayLike,
        action: ArrayLike,
        reward: float,
        next_obs: ArrayLike,
        terminated: bool,
        truncated: bool,
    ) -> None:
        """Store one env step; ``obs`` and ``next_obs`` are the full observations."""
        obs = np.asarray(obs)
        next_obs = np.asarray(next_obs)
        if obs.shape != self.obs_shape or next_obs.shape != self.obs_shape:
            raise ValueError(
                f"expected observations of shape {self.obs_shape}, got {obs.shape} and "
                f"{next_obs.shape}"
            )
        if not self._open:
            self._episodes += 1
            if self.images:
                self._start_episode_frames(obs)
        elif self.images:
            last = self._frames[(self._frames_added - 1) % self.frame_capacity]
            # A mismatch means an episode ended without being told; rebuilding would then splice
            # two episodes into one stack, so refuse rather than store wrong stacks.
            if not np.array_equal(obs[-1], last):
                raise ValueError(
                    "obs does not continue the previous next_obs: pass terminated or truncated "
                    "at the end of an episode, or call end_episode() before a new one"
                )

        slot = self._added % self.capacity
        if self.images:
            self._push_frame(next_obs[-1])
            self._frame[slot] = self._frames_added - 1
            self._first_frame[slot] = self._episode_first_frame
        else:
            self._obs[slot] = obs
            self._next_obs[slot] = next_obs
        self._actions[slot] = action
        self._rewards[slot] = reward
        self._terminated[slot] = bool(terminated)
        self._episode[slot] = self._episodes - 1
        self._added += 1
        self._open = not (terminated or truncated)
        self._drop_overwritten()

    def end_episode(self) -> None:
        """Make the next ``add`` start a new episode (after a reset the memory was not told of,
        e.g. when a run resumes from a checkpoint with a fresh env)."""
        self._open = False

    def _drop_overwritten(self) -> None:
        self._oldest = max(self._oldest, self._added - self.capacity)
        if not self.images:
            return
        # The oldest frame a transition needs never decreases along the stream, so the
        # transitions whose frames are all still in the ring are a suffix of it.
        first_kept_frame = self._frames_added - self.frame_capacity
        while self._oldest < self._added:
            slot = self._oldest % self.capacity
            oldest_needed = max(self._frame[slot] - self.stack, self._first_frame[slot])
            if oldest_needed >= first_kept_frame:
                break
            self._oldest += 1

    # -- sampling ---------------------------------------------------------------------------

    def sample(self, batch_size: int) -> Batch:
        """A minibatch of ``batch_size`` transitions (one in ``online`` mode), with replacement."""
        if len(self) == 0:
            raise ValueError("cannot sample from an empty replay memory")
        if batch_size < 1:
            raise ValueError(f"batch_size must be at least 1, got {batch_size}")
        newest = np.array([self._added - 1], dtype=np.int64)
        if self.mode == "online":
            indices = newest
        elif self.mode == "buffer":
            indices = self._rng.integers(self._oldest, self._added, size=batch_size, dtype=np.int64)
        else:
            uniform = self._rng.integers(self._oldest, self._added, size=batch_size - 1)
            indices = np.concatenate([uniform.astype(np.int64), newest])
        return self._gather(indices)

    def _gather(self, indices: np.ndarray) -> Batch:
        slots = indices % self.capacity
        rewards, terminated, last = self._n_step(indices)
        steps = last - indices + 1
        discounts = np.where(terminated, 0.0, self.gamma**steps).astype(np.float32)
        last_slots = last % self.capacity
        if self.images:
            obs_ids = self._stack_ids(self._frame[slots] - 1, self._first_frame[slots])
            next_ids = self._stack_ids(self._frame[last_slots], self._first_frame[last_slots])
            # One gather into one array for both: for large batches a single allocation is
            # markedly faster than two. The halves are disjoint, so neither aliases the other.
            ids = np.concatenate([obs_ids, next_ids], axis=1) % self.frame_capacity
            frames = self._frames[ids]
            actions = self._actions[slots]
            if self.view_shift is not None:
                frames, actions = self.view_shift(frames, actions, self._shift_rng)
            if self.mirror_action is not None:
                frames, actions = mirror_half(frames, actions, self.mirror_action,
                                              self._shift_rng)
            if self.random_shift:
                frames = shift_stacks(frames, self.random_shift, self._shift_rng)
            obs, next_obs = frames[:, : self.stack], frames[:, self.stack :]
        else:
            obs = self._obs[slots]
            next_obs = self._next_obs[last_slots]
            actions = self._actions[slots]
        return Batch(
            obs=obs,
            actions=actions,
            rewards=rewards,
            next_obs=next_obs,
            terminated=terminated.astype(np.float32),
            discounts=discounts,
            indices=indices,
        )

    def _stack_ids(self, newest: np.ndarray, first: np.ndarray) -> np.ndarray:
        """Global frame indices of the stacks ending at ``newest``, shape (B, stack)."""
        # Frames before the episode's first frame belong to another episode; the env padded
        # with the first frame there, so clamp to it.
        return np.maximum(newest[:, None] + self._stack_offsets, first[:, None])

    def _n_step(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """n-step reward sums, whether the episode terminated within them, and the index of the
        last transition summed (whose next_obs bootstraps). Near the newest transition, or at an
        episode end, fewer than n steps are summed."""
        slots = indices % self.capacity
        rewards = self._rewards[slots].astype(np.float64)
        terminated = self._terminated[slots].copy()
        last = indices.copy()
        running = ~terminated
        episode = self._episode[slots]
        for k in range(1, self.n_step):
            later = indices + k
            later_slots = later % self.capacity
            # Transitions past the newest are not stored yet; a new episode id marks an end.
            running &= later < self._added
            running &= self._episode[later_slots] == episode
            rewards += np.where(running, self.gamma**k * self._rewards[later_slots], 0.0)
            last = np.where(running, later, last)
            ends = running & self._terminated[later_slots]
            terminated |= ends
            running &= ~ends
        return rewards.astype(np.float32), terminated, last

    # -- checkpointing ----------------------------------------------------------------------

    def state_dict(self) -> dict[str, np.ndarray]:
        """The memory's state as numpy arrays. The arrays are views of the live storage (only
        its filled part): save or copy them before adding more transitions."""
        state = {}
        for name, array in self._arrays().items():
            if name == "frames":
                rows = min(self._frames_added, self.frame_capacity)
            else:
                rows = min(self._added, self.capacity)
            state[name] = array[:rows]
        counters = {
            "capacity": self.capacity,
            "frame_capacity": self.frame_capacity,
            "stack": self.stack,
            "added": self._added,
            "oldest": self._oldest,
            "frames_added": self._frames_added,
            "episodes": self._episodes,
            "open": int(self._open),
            "episode_first_frame": self._episode_first_frame,
        }
        state.update({name: np.asarray(value, dtype=np.int64) for name, value in counters.items()})
        rng_json = json.dumps(self._rng.bit_generator.state).encode()
        state["rng_state"] = np.frombuffer(rng_json, dtype=np.uint8).copy()
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a state from ``state_dict`` of a memory built with the same arguments."""
        for name in ("capacity", "frame_capacity", "stack"):
            if int(state[name]) != getattr(self, name):
                raise ValueError(
                    f"{name} is {getattr(self, name)}, the state has {int(state[name])}"
                )
        for name, array in self._arrays().items():
            saved = np.asarray(state[name])
            if saved.shape[1:] != array.shape[1:] or len(saved) > len(array):
                raise ValueError(
                    f"{name} has shape {saved.shape}, expected rows of {array.shape[1:]}"
                )
            array[: len(saved)] = saved
        self._added = int(state["added"])
        self._oldest = int(state["oldest"])
        self._frames_added = int(state["frames_added"])
        self._episodes = int(state["episodes"])
        self._open = bool(int(state["open"]))
        self._episode_first_frame = int(state["episode_first_frame"])
        rng_json = np.asarray(state["rng_state"], dtype=np.uint8).tobytes().decode()
        self._rng.bit_generator.state = json.loads(rng_json)
