"""Action noise for the continuous agents (DDPG, TD3): OU and Gaussian noise, brake pulses, and
the exploration that adds them to the policy's action, scaled by epsilon and clipped.

As in ``exploration``, every object has ``state_dict()`` / ``load_state_dict()`` holding plain,
JSON-able values (the numpy generator's ``bit_generator.state`` included), so a resumed run
continues the same noise sequence.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from .exploration import EpsilonSchedule, as_generator, per_dim


class ActionNoise(Protocol):
    def reset(self) -> None: ...

    def sample(self) -> np.ndarray: ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: Mapping[str, Any]) -> None: ...


class OrnsteinUhlenbeckNoise:
    """Temporally correlated noise, x += theta (mu - x) dt + sigma sqrt(dt) N(0, 1), one process
    per action dimension (steer, accel, brake); scalars apply to every dimension.

    The state persists between calls and ``reset()`` (at an episode start) puts it back at ``x0``,
    by default ``mu``. As a discrete AR(1) process with a = 1 - theta dt the stationary std is
    sigma sqrt(dt / (1 - a**2)), about sigma / sqrt(2 theta) for small theta dt.
    """

    def __init__(
        self,
        theta: ArrayLike,
        mu: ArrayLike,
        sigma: ArrayLike,
        dt: float = 1.0,
        size: int = 3,
        rng: np.random.Generator | int | None = None,
        x0: ArrayLike | None = None,
    ) -> None:
        self.theta = per_dim(theta, size, "theta")
        self.mu = per_dim(mu, size, "mu")
        self.sigma = per_dim(sigma, size, "sigma")
        if dt <= 0.0:
            raise ValueError(f"dt must be positive, got {dt}")
        # Outside 0 <= theta dt < 2 the discrete update does not settle (|1 - theta dt| >= 1).
        if np.any(self.theta * dt < 0.0) or np.any(self.theta * dt >= 2.0):
            raise ValueError(f"theta * dt must be in [0, 2), got {self.theta * dt}")
        if np.any(self.sigma < 0.0):
            raise ValueError(f"sigma must not be negative, got {self.sigma}")
        self.dt = float(dt)
        self.size = int(size)
        self.x0 = self.mu.copy() if x0 is None else per_dim(x0, size, "x0")
        self.rng = as_generator(rng)
        self.x = self.x0.copy()

    def stationary_std(self) -> np.ndarray:
        a = 1.0 - self.theta * self.dt
        with np.errstate(divide="ignore"):
            return self.sigma * np.sqrt(self.dt / (1.0 - a**2))

    def reset(self) -> None:
        self.x = self.x0.copy()

    def sample(self) -> np.ndarray:
        shock = self.rng.standard_normal(self.size)
        self.x = (
            self.x
            + self.theta * (self.mu - self.x) * self.dt
            + self.sigma * np.sqrt(self.dt) * shock
        )
        return self.x.astype(np.float32)

    def state_dict(self) -> dict[str, Any]:
        return {"x": self.x.tolist(), "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.x = per_dim(state["x"], self.size, "x")
        self.rng.bit_generator.state = dict(state["rng"])


class GaussianNoise:
    """Independent noise sigma * N(0, 1) per dimension (TD3's exploration noise)."""

    def __init__(
        self,
        sigma: ArrayLike,
        size: int = 3,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        self.sigma = per_dim(sigma, size, "sigma")
        if np.any(self.sigma < 0.0):
            raise ValueError(f"sigma must not be negative, got {self.sigma}")
        self.size = int(size)
        self.rng = as_generator(rng)

    def reset(self) -> None:
        """Nothing to reset: the noise has no memory."""

    def sample(self) -> np.ndarray:
        return (self.sigma * self.rng.standard_normal(self.size)).astype(np.float32)

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.rng.bit_generator.state = dict(state["rng"])


class BrakePulses:
    """Braking held for a while, over the controls (steer, accel, brake) of a continuous agent.

    At each exploring step with no pulse under way, one starts with probability
    ``rate * epsilon``: for n steps, n uniform in 1..``max_steps``, the brake is pressed at a
    strength drawn uniformly from [0, 1] and the throttle is released. Gaussian noise around a
    policy that does not brake presses the brake by a few hundredths, one step at a time;
    slowing a car for a hairpin takes one to two seconds of braking, so a critic shown only
    that noise never sees a car that braked early enough and learns that braking never pays.
    Draws come from ``rng`` only while pulses are configured (the caller holds none otherwise).
    """

    def __init__(self, rate: float, max_steps: int, rng: np.random.Generator | int | None = None
                 ) -> None:
        if not 0.0 < rate <= 1.0:
            raise ValueError(f"rate is a probability in (0, 1], got {rate}")
        if max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        self.rate, self.max_steps = float(rate), int(max_steps)
        self.rng = as_generator(rng)
        self.left, self.strength = 0, 0.0

    def reset(self) -> None:
        """A new episode: no pulse carries over."""
        self.left = 0

    def apply(self, action: np.ndarray, epsilon: float) -> np.ndarray:
        if self.left == 0:
            if self.rng.random() >= self.rate * epsilon:
                return action
            self.strength = float(self.rng.random())
            self.left = int(self.rng.integers(1, self.max_steps + 1))
        self.left -= 1
        action = np.array(action, copy=True)
        action[1], action[2] = 0.0, self.strength
        return action

    def state_dict(self) -> dict[str, Any]:
        return {"left": self.left, "strength": self.strength, "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.left, self.strength = int(state["left"]), float(state["strength"])
        self.rng.bit_generator.state = dict(state["rng"])


class NoisyContinuousExploration:
    """action = clip(policy_action + epsilon * noise, low, high); without a schedule epsilon is 1.
    With `pulses`, a brake pulse under way (or starting) then overrides throttle and brake.

    Call ``reset()`` at every episode start, so OU noise restarts from x0.
    """

    def __init__(
        self,
        noise: ActionNoise,
        schedule: EpsilonSchedule | None,
        low: ArrayLike,
        high: ArrayLike,
        pulses: BrakePulses | None = None,
    ) -> None:
        self.noise = noise
        self.schedule = schedule
        self.pulses = pulses
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        if np.any(self.low > self.high):
            raise ValueError(f"low {self.low} is above high {self.high}")

    @property
    def epsilon(self) -> float:
        return 1.0 if self.schedule is None else self.schedule.value

    def reset(self) -> None:
        self.noise.reset()
        if self.pulses is not None:
            self.pulses.reset()

    def select(self, policy_action: ArrayLike) -> np.ndarray:
        action = np.asarray(policy_action, dtype=np.float64) + self.epsilon * self.noise.sample()
        action = np.clip(action, self.low, self.high)
        if self.pulses is not None:
            action = self.pulses.apply(action, self.epsilon)
        return action.astype(np.float32)

    def state_dict(self) -> dict[str, Any]:
        state: dict[str, Any] = {"noise": self.noise.state_dict()}
        if self.schedule is not None:
            state["schedule"] = self.schedule.state_dict()
        if self.pulses is not None:
            state["pulses"] = self.pulses.state_dict()
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.noise.load_state_dict(state["noise"])
        if self.schedule is not None:
            self.schedule.load_state_dict(state["schedule"])
        if self.pulses is not None:
            self.pulses.load_state_dict(state["pulses"])
