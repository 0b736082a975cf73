"""`DatasetReplayEnv`: a recorded dataset played back as a gymnasium env.

Observations are the same as Race-v0's: the last `stack` gray frames, oldest first, the reset
frame repeated at the start, rebuilt from the frames stored once each. A recording cannot be
steered, so the given action does not change what comes next: ``step(action)`` returns the
recorded next frame, reward, terminated/truncated flags and info, whatever the action. It
does compare: ``info["recorded_action"]`` is the action that was taken at that step, and
``info["action_delta"]`` the given action minus it (when the given action is three numbers),
so a policy can be scored against the recorded driver. ``step(None)`` is allowed.

Episode choice: ``reset(options={"episode": i})`` plays the i-th episode of the dataset;
otherwise ``order="sequential"`` plays them in order and wraps round (a reset with a seed
starts again from the first), and ``order="random"`` draws one with the env's seeded RNG.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import h5py
import numpy as np
from gymnasium import spaces

from pixeldrive.actuation import ACTION_HIGH, ACTION_LOW

from ..data import CorruptEpisodeError, Dataset, Episode


class DatasetReplayEnv(gym.Env):
    """Plays the episodes of a dataset back, step by recorded step.

    Args:
        dataset: a `Dataset` or the path of one.
        episodes: positions of the episodes to play (default: all).
        order: "sequential" or "random" (see the module docstring).
        stack: frames per observation (default: the dataset's).
        render_mode: None or "rgb_array": the raw colour frame where the dataset has one,
            else the gray frame as RGB.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, dataset: Dataset | str | os.PathLike, episodes: Sequence[int] | None = None,
                 order: str = "sequential", stack: int | None = None,
                 render_mode: str | None = None) -> None:
        self.dataset = dataset if isinstance(dataset, Dataset) else Dataset(dataset)
        if len(self.dataset) == 0:
            raise ValueError(f"dataset {self.dataset.root} has no episodes to replay")
        if order not in ("sequential", "random"):
            raise ValueError(f"order must be 'sequential' or 'random', got {order!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.episodes = list(range(len(self.dataset))) if episodes is None else [
            self._position(i) for i in episodes]
        if not self.episodes:
            raise ValueError("episodes: the list of episodes to replay is empty")
        self.order, self.render_mode = order, render_mode
        self.stack = int(stack or self.dataset.stack)
        if self.stack < 1:
            raise ValueError(f"stack must be at least 1, got {stack}")
        h, w = self.dataset.frame_shape
        self.observation_space = spaces.Box(0, 255, (self.stack, h, w), np.uint8)
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        fps = self.dataset.manifest.get("fps")
        spec = self.dataset.manifest.get("env_spec") or {}
        kwargs = spec.get("kwargs") or {}
        if fps is None and "physics_dt" in kwargs and "action_repeat" in kwargs:
            fps = 1 / (kwargs["physics_dt"] * kwargs["action_repeat"])
        self.metadata = {**self.metadata, "render_fps": round(fps or 10)}
        self._cursor = 0
        self._ep: Episode | None = None
        self._raw: h5py.File | None = None
        self._t = 0

    def _position(self, i: int) -> int:
        n = len(self.dataset)
        if not -n <= int(i) < n:
            raise ValueError(f"episode {i} is out of range: the dataset has {n} episodes")
        return int(i) % n

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "episode" in options:
            pos = self._position(options["episode"])
        elif self.order == "random":
            pos = self.episodes[int(self.np_random.integers(len(self.episodes)))]
        else:
            if seed is not None:
                self._cursor = 0
            pos = self.episodes[self._cursor % len(self.episodes)]
            self._cursor += 1
        self._close_raw()
        self._ep = self.dataset.episode(pos)
        self._t = 0
        return self._obs(0), self._info(0)

    def step(self, action: Any = None):
        ep = self._ep
        if ep is None:
            raise RuntimeError("DatasetReplayEnv.step called before reset")
        if self._t >= ep.steps:
            raise RuntimeError(f"episode {ep.index} has ended after {ep.steps} steps; call reset")
        t = self._t
        self._t += 1
        info = self._info(self._t)
        recorded = ep.actions[t].copy()
        info["recorded_action"] = recorded
        if ep.action_index is not None:
            info["recorded_action_index"] = int(ep.action_index[t])
        if action is not None:
            given = np.asarray(action, np.float32).reshape(-1)
            if given.shape == (3,):
                info["action_delta"] = given - recorded
        return (self._obs(self._t), float(ep.rewards[t]), bool(ep.terminations[t]),
                bool(ep.truncations[t]), info)

    def render(self):
        if self.render_mode != "rgb_array" or self._ep is None:
            return None
        ep = self._ep
        if self._raw is None:
            try:
                self._raw = h5py.File(ep.path, "r")
            except OSError as exc:
                raise CorruptEpisodeError(ep.index, ep.path, f"cannot reopen ({exc})") from exc
        if "raw" in self._raw:
            try:
                return self._raw["raw"][self._t]
            except OSError as exc:
                raise CorruptEpisodeError(ep.index, ep.path, f"raw frame {self._t}: {exc}") from exc
        return np.repeat(ep.frames[self._t][:, :, None], 3, axis=2)

    def close(self) -> None:
        self._close_raw()
        super().close()

    # -- helpers ------------------------------------------------------------------------------
    def _close_raw(self) -> None:
        if self._raw is not None:
            self._raw.close()
            self._raw = None

    def _obs(self, k: int) -> np.ndarray:
        return np.ascontiguousarray(self._ep.observation(k, self.stack))

    def _info(self, k: int) -> dict[str, Any]:
        ep = self._ep
        # the recorded info wins over these three if it has fields of the same names
        return {"dataset_episode": ep.index, "dataset_step": k,
                "timestamp": float(ep.timestamps[k]), **ep.info(k)}

    @property
    def episode(self) -> Episode | None:
        """The episode being played."""
        return self._ep
