"""What an actor sends the learner: a piece of one episode, each frame in it once.

An image observation is a stack of frames, oldest first, and each step pushes one new frame
(the convention `agents.replay.ReplayMemory` relies on), so T consecutive transitions hold
`stack + T` distinct frames: the first observation's stack, then the newest frame of each
next observation. That is what a segment carries, ~1 frame per transition instead of the
2·stack of whole (obs, next_obs) pairs. Vector observations (the sim's state) are sent whole:
T + 1 of them. A segment never spans two episodes: only its last transition can end one.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# the fields of an episode's last info dict that the run's episodes.jsonl keeps
INFO_FIELDS = ("laps_done", "track_seed", "termination")


@dataclass
class Segment:
    actor: int  # the actor slot that sent it
    generation: int  # how many times that slot's actor was replaced before this one
    episode: int  # the actor's own episode count
    first_step: int  # the episode step of its first transition
    observations: np.ndarray  # images: (stack + T, H, W) frames; vectors: (T + 1, D)
    actions: np.ndarray  # (T, ...)
    rewards: np.ndarray  # (T,) float32
    stack: int  # frames per observation; 0 for vector observations
    terminated: bool = False  # of the last transition
    truncated: bool = False  # of the last transition
    # when the last transition ended the episode: its return, steps and INFO_FIELDS of its info
    episode_end: dict[str, Any] | None = None

    def __len__(self) -> int:
        return len(self.rewards)

    @property
    def nbytes(self) -> int:
        """Bytes of its arrays: what crosses the wire, less a few hundred bytes of framing."""
        return self.observations.nbytes + self.actions.nbytes + self.rewards.nbytes

    def transitions(self) -> Iterator[tuple[np.ndarray, Any, float, np.ndarray, bool, bool]]:
        """(obs, action, reward, next_obs, terminated, truncated) as the env gave them, the
        arguments of `ReplayMemory.add`; the observations are views into the segment."""
        last = len(self) - 1
        o = self.observations
        for t in range(len(self)):
            obs, next_obs = (o[t:t + self.stack], o[t + 1:t + 1 + self.stack]) if self.stack \
                else (o[t], o[t + 1])
            yield (obs, self.actions[t], float(self.rewards[t]), next_obs,
                   self.terminated and t == last, self.truncated and t == last)


@dataclass
class SegmentRecorder:
    """Collects the transitions of one actor into segments (the actor's side of the wire)."""

    images: bool
    _observations: list[np.ndarray] = field(default_factory=list)
    _actions: list[Any] = field(default_factory=list)
    _rewards: list[float] = field(default_factory=list)
    _last: np.ndarray | None = None

    def start(self, obs: np.ndarray) -> None:
        """Begin a segment at observation `obs` (at a reset or where the last one stopped)."""
        obs = np.asarray(obs)
        self._observations = [f.copy() for f in obs] if self.images else [obs.copy()]
        self._actions, self._rewards, self._last = [], [], obs

    def add(self, action: Any, reward: float, next_obs: np.ndarray) -> None:
        next_obs = np.asarray(next_obs)
        if self.images:
            # a stack that does not slide by one frame would be rebuilt wrong by the learner
            if not np.array_equal(next_obs[:-1], self._last[1:]):
                raise ValueError("the env's observation stacks do not slide by one frame per "
                                 "step, so they cannot be sent a frame at a time; distributed "
                                 "training needs a frame-stacked pixel env (sim or gym:)")
            self._observations.append(next_obs[-1].copy())
        else:
            self._observations.append(next_obs.copy())
        self._actions.append(action)
        self._rewards.append(float(reward))
        self._last = next_obs

    def __len__(self) -> int:
        return len(self._rewards)

    def take(self, actor: int, generation: int, episode: int, first_step: int,
             terminated: bool, truncated: bool, episode_end: dict[str, Any] | None,
             action_dtype: Any) -> Segment:
        stack = len(self._last) if self.images else 0
        return Segment(actor, generation, episode, first_step,
                       np.stack(self._observations), np.asarray(self._actions, action_dtype),
                       np.asarray(self._rewards, np.float32), stack, bool(terminated),
                       bool(truncated), episode_end)


def episode_info(info: dict[str, Any]) -> dict[str, Any]:
    """The fields of an episode's last info that the learner logs, as plain Python values."""
    out = {}
    for key in INFO_FIELDS:
        value = info.get(key)
        out[key] = value.item() if isinstance(value, np.generic) else value
    return out
