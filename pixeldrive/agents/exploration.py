"""Exploration: epsilon schedules and epsilon-greedy action choice (the continuous agents'
action noise is in ``noise``).

``EpsilonSchedule`` takes the fields of the training language's strategy block as they are named
there: ``epsilon``, ``method`` (linear | exponential | none), ``epsilon_decay``,
``epsilon_decay_start``, ``min_epsilon`` and ``epsilon_decay_per_step``. For the discrete agent
(DQN) epsilon is the probability of a random action; for the continuous agents (DDPG, TD3) it
scales the action noise.

Every object has ``state_dict()`` / ``load_state_dict()`` holding plain numbers, lists and the
numpy generator's ``bit_generator.state`` (a dict of str and int), all JSON-able, so a resumed run
continues the same schedule and the same noise sequence.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

Method = Literal["linear", "exponential", "none"]
METHODS: tuple[str, ...] = ("linear", "exponential", "none")
STRATEGY_FIELDS: tuple[str, ...] = (
    "epsilon",
    "method",
    "epsilon_decay",
    "epsilon_decay_start",
    "min_epsilon",
    "epsilon_decay_per_step",
)

# Linear decay by float steps can land a hair above the floor (1.0 - 99 * 0.01 > 0.01); values
# this close count as having reached it, so the floor is hit at the step the arithmetic says.
_FLOOR_TOLERANCE = 1e-9


def as_generator(rng: np.random.Generator | int | None) -> np.random.Generator:
    """A generator as given, or a new one seeded with ``rng``."""
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def per_dim(value: ArrayLike, size: int, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim > 1 or (array.ndim == 1 and array.shape[0] != size):
        raise ValueError(f"{name} must be a scalar or have {size} values, got shape {array.shape}")
    return np.broadcast_to(array, (size,)).copy()


class EpsilonSchedule:
    """Epsilon as a function of t, counted in episodes, or in env steps when
    ``epsilon_decay_per_step``. Epsilon stays at ``epsilon`` up to t = ``epsilon_decay_start``,
    then, after k more units:

    * linear: ``max(epsilon - k * epsilon_decay, min_epsilon)``
    * exponential: ``max(epsilon * epsilon_decay**k, min_epsilon)``
    * none: ``epsilon``
    """

    def __init__(
        self,
        epsilon: float = 1.0,
        method: Method = "linear",
        epsilon_decay: float = 0.0,
        epsilon_decay_start: int = 0,
        min_epsilon: float = 0.0,
        epsilon_decay_per_step: bool = False,
    ) -> None:
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        if epsilon < 0.0 or min_epsilon < 0.0:
            raise ValueError("epsilon and min_epsilon must not be negative")
        if method != "none" and min_epsilon > epsilon:
            raise ValueError(f"min_epsilon {min_epsilon} is above epsilon {epsilon}")
        if method == "linear" and epsilon_decay < 0.0:
            raise ValueError(f"linear epsilon_decay must not be negative, got {epsilon_decay}")
        if method == "exponential" and not 0.0 < epsilon_decay <= 1.0:
            raise ValueError(f"exponential epsilon_decay must be in (0, 1], got {epsilon_decay}")
        if epsilon_decay_start < 0:
            raise ValueError(f"epsilon_decay_start must not be negative, got {epsilon_decay_start}")
        self.epsilon = float(epsilon)
        self.method = method
        self.epsilon_decay = float(epsilon_decay)
        self.epsilon_decay_start = int(epsilon_decay_start)
        self.min_epsilon = float(min_epsilon)
        self.epsilon_decay_per_step = bool(epsilon_decay_per_step)
        self.t = 0

    @classmethod
    def from_strategy(cls, strategy: Mapping[str, Any]) -> EpsilonSchedule:
        """A schedule from a strategy block; its other fields (noise parameters) are left out."""
        return cls(**{name: strategy[name] for name in STRATEGY_FIELDS if name in strategy})

    @property
    def unit(self) -> str:
        return "step" if self.epsilon_decay_per_step else "episode"

    def value_at(self, t: int) -> float:
        k = max(0, t - self.epsilon_decay_start)
        if self.method == "none" or k == 0:
            return self.epsilon
        if self.method == "linear":
            value = self.epsilon - k * self.epsilon_decay
        else:
            value = self.epsilon * self.epsilon_decay**k
        if value <= self.min_epsilon + _FLOOR_TOLERANCE:
            return self.min_epsilon
        return value

    @property
    def value(self) -> float:
        return self.value_at(self.t)

    def step(self) -> float:
        """Advance one unit; returns the new epsilon."""
        self.t += 1
        return self.value

    def observe(self, episode_ended: bool) -> float:
        """Call once per env step: advances every step, or at episode ends, as the unit says."""
        if self.epsilon_decay_per_step or episode_ended:
            self.step()
        return self.value

    def state_dict(self) -> dict[str, Any]:
        return {"t": self.t}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.t = int(state["t"])


class EpsilonGreedy:
    """With probability epsilon a random action (the greedy one included), else the greedy
    action. Random actions are uniform, or drawn from `weights` (one probability per action).
    `select` works on one action or on an array of them (vectorized envs).

    With `hold` (ε-z-greedy, Dabney et al. 2021), `explore()` keeps each random action for n
    steps, n drawn from a zeta distribution of exponent `hold` and capped at `max_hold`: one
    step of random braking barely slows a car, a second of it does.
    """

    def __init__(
        self,
        n_actions: int,
        schedule: EpsilonSchedule,
        rng: np.random.Generator | int | None = None,
        weights: ArrayLike | None = None,
        hold: float | None = None,
        max_hold: int = 100,
    ) -> None:
        if hold is not None and not hold > 1.0:
            raise ValueError(f"hold is a zeta exponent, above 1; got {hold}")
        if max_hold < 1:
            raise ValueError(f"max_hold must be at least 1, got {max_hold}")
        self.hold, self.max_hold = hold, int(max_hold)
        self._held, self._left = 0, 0
        if n_actions < 1:
            raise ValueError(f"n_actions must be at least 1, got {n_actions}")
        if schedule.epsilon > 1.0:
            raise ValueError(f"epsilon is a probability here, got {schedule.epsilon}")
        self.n_actions = int(n_actions)
        self.schedule = schedule
        self.rng = as_generator(rng)
        self.cumulative: np.ndarray | None = None
        if weights is not None:
            w = np.asarray(weights, dtype=np.float64)
            if w.shape != (self.n_actions,) or np.any(w < 0) or not w.sum() > 0:
                raise ValueError(f"weights must be {self.n_actions} non-negative numbers with a "
                                 "positive sum")
            self.cumulative = np.cumsum(w / w.sum())

    def select(self, greedy_action: int | np.ndarray) -> int | np.ndarray:
        greedy = np.asarray(greedy_action, dtype=np.int64)
        # Draw both numbers every call so the random stream does not depend on epsilon.
        explore = self.rng.random(greedy.shape) < self.schedule.value
        random_action = self.random_action(greedy.shape)
        chosen = np.where(explore, random_action, greedy)
        return int(chosen) if chosen.ndim == 0 else chosen

    def explore(self) -> int | None:
        """This step's exploring action for one env, or None where the greedy one is due."""
        if self._left > 0:
            self._left -= 1
            return self._held
        if self.rng.random() >= self.schedule.value:
            return None
        action = int(self.random_action())
        if self.hold is not None:
            self._held = action
            self._left = min(int(self.rng.zipf(self.hold)), self.max_hold) - 1
        return action

    def end_hold(self) -> None:
        """A new episode: no random action carries over."""
        self._left = 0

    def random_action(self, shape: tuple[int, ...] = ()) -> np.ndarray:
        """Random actions of `shape`, uniform or under `weights`."""
        if self.cumulative is None:
            return self.rng.integers(self.n_actions, size=shape)
        u = self.rng.random(shape)
        return np.minimum(np.searchsorted(self.cumulative, u, side="right"), self.n_actions - 1)

    def state_dict(self) -> dict[str, Any]:
        return {"schedule": self.schedule.state_dict(), "rng": self.rng.bit_generator.state,
                "held": self._held, "left": self._left}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.schedule.load_state_dict(state["schedule"])
        self.rng.bit_generator.state = dict(state["rng"])
        self._held, self._left = int(state.get("held", 0)), int(state.get("left", 0))
