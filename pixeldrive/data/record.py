"""`record`: drive any frame-stacking gymnasium env with any controller into a dataset.

The source is any env whose observations are gray frame stacks (stack, H, W) uint8 under the
Race-v0 convention (the reset frame repeated, one new frame per step); the controller is any
callable ``controller(obs) -> action``, the project's action-function convention (the
scripted drivers of `pixeldrive.controllers`, a trained agent's greedy policy), so
the sim with a scripted driver, the screen with a keyboard or an agent all plug in the same
way.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..episodes import Controller, EpisodeStats, Step, run_episode
from .format import spec_dict
from .writer import DatasetWriter, EpisodeSummary


def _frame_layout(space: gym.Space) -> tuple[int, tuple[int, int]]:
    if (isinstance(space, spaces.Box) and space.dtype == np.uint8
            and len(space.shape) in (2, 3)):
        shape = space.shape
        return (1, shape) if len(shape) == 2 else (shape[0], shape[1:])
    raise ValueError(f"recording needs gray frame observations, (stack, H, W) or (H, W) uint8; "
                     f"this env's observation space is {space}")


def _discrete_table(env: gym.Env) -> tuple[np.ndarray | None, dict | None]:
    if not isinstance(env.action_space, spaces.Discrete):
        return None, None
    try:
        table = np.asarray(env.get_wrapper_attr("table"), np.float32)
    except AttributeError as exc:
        raise ValueError("a discrete action space can be recorded only through a wrapper with a "
                         "`table` of (steer, accel, brake) rows, like DiscretizeControls") from exc
    if table.shape != (int(env.action_space.n), 3):
        raise ValueError(f"the action table has shape {table.shape}, expected "
                         f"({env.action_space.n}, 3)")
    try:
        levels = [int(v) for v in env.get_wrapper_attr("shape")]
    except AttributeError:
        levels = None
    return table, {"n": int(env.action_space.n), "levels": levels}


def writer_for_env(path: str | os.PathLike, env: gym.Env, *, source: str, force: bool = False,
                   game_profile: str | None = None,
                   preprocessing: Mapping[str, Any] | None = None,
                   rewards: str | None = None) -> DatasetWriter:
    """A `DatasetWriter` whose manifest describes `env` (frame size, stack, spec, actions)."""
    stack, shape = _frame_layout(env.observation_space)
    _, discrete = _discrete_table(env)
    return DatasetWriter(path, source=source, frame_shape=shape, stack=stack, force=force,
                         preprocessing=preprocessing, game_profile=game_profile,
                         env_spec=spec_dict(env.spec), discrete=discrete, rewards=rewards)


class RecordingBudget(gym.Wrapper):
    """Ends a recording after `steps` env steps or `seconds` of wall time, all episodes together.

    A real-time source (a game on the screen) has episodes of minutes, so a recording is sized
    in time rather than in episodes. The step that spends the budget is truncated (`info`
    "termination" "budget"), so the episode in progress is stored, ending there, and
    `exhausted` tells `record` to begin no other. The clock starts at the first reset.
    """

    def __init__(self, env: gym.Env, *, steps: int | None = None, seconds: float | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(env)
        if steps is None and seconds is None:
            raise ValueError("a recording budget needs steps or seconds")
        if (steps is not None and steps < 1) or (seconds is not None and not seconds > 0):
            raise ValueError(f"a recording budget must be positive, got steps={steps}, "
                             f"seconds={seconds}")
        self.steps, self.seconds, self.clock = steps, seconds, clock
        self.taken = 0
        self._start: float | None = None

    @property
    def elapsed(self) -> float:
        """Seconds since the first reset (0 before it)."""
        return 0.0 if self._start is None else self.clock() - self._start

    @property
    def exhausted(self) -> bool:
        return ((self.steps is not None and self.taken >= self.steps)
                or (self.seconds is not None and self.elapsed >= self.seconds))

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        if self._start is None:
            self._start = self.clock()
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.taken += 1
        if self.exhausted and not (terminated or truncated):
            truncated, info = True, {**info, "termination": "budget"}
        return obs, reward, terminated, truncated, info


class _Frames:
    """The newest frame of each observation, checked against the rolling-stack convention.

    Storing one frame per step is lossless only if every stack is the previous one shifted by
    one frame; anything else would be rebuilt wrong on reading, so it is refused here.
    """

    def __init__(self, stack: int) -> None:
        self.stack = stack
        self.prev: np.ndarray | None = None

    def first(self, obs: Any) -> np.ndarray:
        o = np.asarray(obs)
        if self.stack > 1 and not (o == o[-1]).all():
            raise ValueError("the reset observation is not its first frame repeated, so frames "
                             "cannot be stored once each; record an env that stacks like Race-v0")
        self.prev = o
        return o[-1] if self.stack > 1 else o

    def next(self, obs: Any) -> np.ndarray:
        o = np.asarray(obs)
        if self.stack > 1 and not np.array_equal(o[:-1], self.prev[1:]):
            raise ValueError("an observation is not the previous stack shifted by one frame, so "
                             "frames cannot be stored once each; record an env that stacks like "
                             "Race-v0")
        self.prev = o
        return o[-1] if self.stack > 1 else o


class _EpisodeRecorder:
    """One episode's steps into the writer: the stored action is the label's answer, taken
    before the step, and the executed one is the controller's."""

    def __init__(self, env: gym.Env, writer: DatasetWriter, controller: Controller,
                 label: Controller | None, table: np.ndarray | None, stack: int, raw: bool,
                 episode: int, seed: int | None, meta: Mapping[str, Any],
                 on_step: Callable[[int, int], None] | None) -> None:
        self.env, self.writer, self.controller, self.label = env, writer, controller, label
        self.table, self.raw, self.frames = table, raw, _Frames(stack)
        self.episode, self.seed, self.meta, self.on_step = episode, seed, meta, on_step
        self.stored: Any = None

    def act(self, obs: Any) -> Any:
        action = self.controller(obs)
        self.stored = action if self.label is None else self.label(obs)
        return action

    def begin(self, obs: Any, info: Mapping[str, Any]) -> None:
        self.writer.begin_episode(self.frames.first(obs), info,
                                  raw=self.env.render() if self.raw else None, seed=self.seed,
                                  meta=self.meta)
        reset = getattr(self.controller, "reset", None)
        if callable(reset):
            reset()

    def add(self, step: Step, _: EpisodeStats) -> None:
        if self.table is not None:
            index = int(self.stored)
            controls = self.table[index]
        else:
            index = None
            box = self.env.action_space
            controls = np.clip(np.asarray(self.stored, np.float32), box.low, box.high)
        self.writer.add_step(controls, step.reward, step.terminated, step.truncated,
                             self.frames.next(step.obs), step.info,
                             raw=self.env.render() if self.raw else None, action_index=index)
        if self.on_step:
            self.on_step(self.episode, step.index)


def record(env: gym.Env, controller: Controller, episodes: int | None, writer: DatasetWriter, *,
           seed: int | None = None, raw: bool = False, options: Mapping[str, Any] | None = None,
           meta: Mapping[str, Any] | None = None, label: Controller | None = None,
           on_step: Callable[[int, int], None] | None = None,
           on_episode: Callable[[EpisodeSummary], None] | None = None,
           budget: RecordingBudget | None = None) -> list[EpisodeSummary]:
    """Drives `episodes` episodes and writes each into `writer` as it ends.

    With `budget` (a `RecordingBudget` among `env`'s wrappers), recording also stops once it
    is spent, the episode it cut short stored; `episodes` None then records until it is.

    Episode ``k`` is reset with ``seed + k`` when a seed is given. With `raw`, `env.render()`
    (render_mode "rgb_array") is stored beside every frame. A controller with a ``reset()``
    method has it called at the start of every episode. An exception, Ctrl-C included, drops
    the episode in progress and propagates; the episodes written before it stay.
    `on_step(episode, steps)` and `on_episode(summary)` report progress. Each episode's
    `meta` holds `meta` and the env's spec.

    With `label`, the stored action of each step is ``label(obs)`` while the env is driven by
    ``controller(obs)``: a trained agent drives and the expert's answer in the states the
    agent reaches is kept, the corrections DAgger aggregates into the demonstrations. `label`
    is called before the step, so a scripted driver reading the sim sees the same state.
    """
    if episodes is None and budget is None:
        raise ValueError("record needs a number of episodes or a budget")
    if episodes is not None and episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if raw and getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError("raw frames need an env made with render_mode='rgb_array'")
    stack, shape = _frame_layout(env.observation_space)
    if (stack, shape) != (writer.stack, writer.frame_shape):
        raise ValueError(f"the env gives {stack} × {shape} observations, the dataset holds "
                         f"{writer.stack} × {writer.frame_shape}")
    table, _ = _discrete_table(env)
    # per episode too: episodes appended later may come from an env made with other arguments
    meta = {**dict(meta or {}), "env_spec": spec_dict(env.spec)}
    done: list[EpisodeSummary] = []
    k = 0
    while (episodes is None or k < episodes) and not (budget is not None and budget.exhausted):
        ep_seed = None if seed is None else seed + k
        episode = _EpisodeRecorder(env, writer, controller, label, table, stack, raw, k,
                                   ep_seed, meta, on_step)
        try:
            run_episode(env, episode.act, episode=k, seed=ep_seed, options=options,
                        on_reset=episode.begin, on_step=episode.add)
            summary = writer.end_episode()
        except BaseException:
            writer.abort_episode()
            raise
        done.append(summary)
        if on_episode:
            on_episode(summary)
        k += 1
    return done
