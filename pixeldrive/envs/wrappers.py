"""Action wrappers: `Discretize1053` (and any other grid of steer × accel × brake levels),
`DiscretizeBox` (a grid over any bounded box of actions, for gym: envs), and
`ControlDisturbance` (noise injected into executed controls while recording demonstrations)."""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces


def control_levels(n_steer: int, n_accel: int, n_brake: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The steer, accel and brake levels of `DiscretizeControls` (one accel level is full
    throttle, one brake level no brake)."""
    for name, n in (("n_steer", n_steer), ("n_accel", n_accel), ("n_brake", n_brake)):
        if n < 1 or (name == "n_steer" and n < 2):
            raise ValueError(f"{name} must be at least {2 if name == 'n_steer' else 1}, got {n}")
    steer = np.linspace(-1.0, 1.0, n_steer, dtype=np.float32)
    accel = np.linspace(0.0, 1.0, n_accel, dtype=np.float32) if n_accel > 1 \
        else np.ones(1, np.float32)
    brake = np.linspace(0.0, 1.0, n_brake, dtype=np.float32) if n_brake > 1 \
        else np.zeros(1, np.float32)
    return steer, accel, brake


def control_table(n_steer: int, n_accel: int, n_brake: int) -> np.ndarray:
    """`(n, 3)` float32: row i is the (steer, accel, brake) of discrete action i, in
    `DiscretizeControls`' index order."""
    s, a, b = np.meshgrid(*control_levels(n_steer, n_accel, n_brake), indexing="ij")
    return np.stack([s.ravel(), a.ravel(), b.ravel()], axis=1).astype(np.float32)


class DiscretizeBox(gym.ActionWrapper):
    """`Discrete(bins ** D)` over a D-dimensional bounded Box: `bins` evenly spaced levels
    from low to high per dimension (bounds included), every combination one action. Index
    order: the last dimension varies fastest, so index 0 is `low` and the last is `high`.
    The seed paper's Lunar Lander discretisation is `bins=5` on the two engines: 25 actions."""

    def __init__(self, env: gym.Env, bins: int = 5) -> None:
        super().__init__(env)
        space = env.action_space
        if not (isinstance(space, spaces.Box) and len(space.shape) == 1
                and np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
            raise ValueError(f"DiscretizeBox needs a bounded 1-D Box action space, got {space}")
        if bins < 2:
            raise ValueError(f"bins must be at least 2, got {bins}")
        levels = [np.linspace(lo, hi, bins, dtype=np.float32)
                  for lo, hi in zip(space.low, space.high, strict=True)]
        grids = np.meshgrid(*levels, indexing="ij")
        self.table = np.stack([g.ravel() for g in grids], axis=1).astype(space.dtype)
        self.action_space = spaces.Discrete(len(self.table))

    def action(self, action: int) -> np.ndarray:
        index = int(action)
        if not 0 <= index < len(self.table):
            raise ValueError(f"discrete action must be in [0, {len(self.table)}), got {action!r}")
        return self.table[index].copy()


class DiscretizeControls(gym.ActionWrapper):
    """`Discrete(n_steer * n_accel * n_brake)` over evenly spaced control levels.

    Index order: ``index = (i_steer * n_accel + i_accel) * n_brake + i_brake``, where level
    ``i_steer`` is ``linspace(-1, 1, n_steer)[i_steer]`` (0 = full left) and accel/brake
    levels are ``linspace(0, 1, n)``. So index 0 is full left with no pedals, and the brake
    level varies fastest.
    """

    def __init__(self, env: gym.Env, n_steer: int = 13, n_accel: int = 9, n_brake: int = 9):
        super().__init__(env)
        self.steer_levels, self.accel_levels, self.brake_levels = control_levels(
            n_steer, n_accel, n_brake)
        self.shape = (n_steer, n_accel, n_brake)
        self.action_space = spaces.Discrete(n_steer * n_accel * n_brake)
        # the whole table up front: action() is then one row lookup
        self.table = control_table(n_steer, n_accel, n_brake)

    def action(self, action: int) -> np.ndarray:
        index = int(action)
        if not 0 <= index < len(self.table):
            raise ValueError(f"discrete action must be in [0, {len(self.table)}), got {action!r}")
        return self.table[index].copy()

    def index_of(self, controls) -> int:
        """The index whose levels are nearest to continuous (steer, accel, brake)."""
        c = np.asarray(controls, dtype=np.float64).reshape(3)
        i_s = int(np.abs(self.steer_levels - c[0]).argmin())
        i_a = int(np.abs(self.accel_levels - c[1]).argmin())
        i_b = int(np.abs(self.brake_levels - c[2]).argmin())
        return (i_s * self.shape[1] + i_a) * self.shape[2] + i_b

    def mirrored_indices(self) -> np.ndarray:
        """For every index, the index of the same pedals with the steer level reflected (full
        left ↔ full right): how a left-right mirror image of the scene maps the actions."""
        n_steer = self.shape[0]
        i = np.arange(len(self.table))
        i_steer, rest = np.divmod(i, self.shape[1] * self.shape[2])
        return (n_steer - 1 - i_steer) * self.shape[1] * self.shape[2] + rest


class Discretize1053(DiscretizeControls):
    """`Discrete(1053)` = 13 steer × 9 accel × 9 brake levels (see `DiscretizeControls`): the
    1053-action DQN's space of the design, as a ready-made wrapper for users' own agents and
    for third-party libraries (the SB3 comparison in `benchmarks/train_throughput.py`); the
    Trainer builds the same grid from `env.discrete`."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env, 13, 9, 9)


class SymmetricActions(gym.wrappers.RescaleAction):
    """Race-v0's controls on [-1, 1]³, for libraries that expect a symmetric action box (SB3
    warns otherwise, and its noise and tanh-squashed policies assume one): steer as it is,
    accel and brake mapped from [-1, 1] onto [0, 1] (−1 = released, 1 = fully pressed).
    gymnasium's `RescaleAction(env, -1, 1)` with float32 bounds; no arguments, so rl-zoo's
    `env_wrapper` can name it alone."""

    def __init__(self, env: gym.Env) -> None:
        one = np.ones(env.action_space.shape, np.float32)
        super().__init__(env, min_action=-one, max_action=one)


class ControlDisturbance(gym.ActionWrapper):
    """Adds slowly drifting noise to the executed controls (the commanded ones stay as given).

    Recording an expert through this wrapper stores the expert's commands while the car goes
    where the disturbed controls take it, so the dataset shows how the expert recovers from
    states it would never reach on its own: behaviour cloning from such data does not drift
    off the road at its first mistake (noise injection, as in DART). The noise is an
    Ornstein-Uhlenbeck process per control, reset every episode; `sigma` is its stationary
    standard deviation per control (steer, accel, brake), `theta` its mean-reversion rate per
    step. `info` gains `executed_steer`, `executed_accel` and `executed_brake`: what reached
    the car.
    """

    def __init__(self, env: gym.Env, sigma=(0.3, 0.0, 0.0), theta: float = 0.15,
                 seed: int | None = None) -> None:
        super().__init__(env)
        self.sigma = np.asarray(sigma, np.float64).reshape(3)
        if (self.sigma < 0).any() or not np.isfinite(self.sigma).all():
            raise ValueError(f"disturbance sigma must be three finite values ≥ 0, got {sigma!r}")
        if not 0.0 < theta <= 1.0:
            raise ValueError(f"disturbance theta must be in (0, 1], got {theta}")
        self.theta = float(theta)
        self._rng = np.random.default_rng(seed)
        self._x = np.zeros(3)
        self._executed = np.zeros(3, np.float32)

    def reset(self, **kwargs):
        self._x = np.zeros(3)
        return self.env.reset(**kwargs)

    def action(self, action) -> np.ndarray:
        # x ← (1−θ)x + σ√(1−(1−θ)²)·ε keeps the stationary deviation at σ
        keep = 1.0 - self.theta
        self._x = keep * self._x + self.sigma * np.sqrt(1.0 - keep * keep) * \
            self._rng.standard_normal(3)
        a = np.asarray(action, np.float64).reshape(3) + self._x
        lo, hi = self.action_space.low, self.action_space.high
        self._executed = np.clip(a, lo, hi).astype(np.float32)
        return self._executed

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        e = self._executed
        info = {**info, "executed_steer": float(e[0]), "executed_accel": float(e[1]),
                "executed_brake": float(e[2])}
        return obs, reward, terminated, truncated, info


class WeightedDiscrete(spaces.Discrete):
    """`Discrete(n)` whose `sample()` draws from given probabilities instead of uniformly:
    the action space `RandomBrakeSampling` gives an env, for libraries that explore by
    sampling it."""

    def __init__(self, probabilities, seed: int | None = None) -> None:
        p = np.asarray(probabilities, np.float64)
        if p.ndim != 1 or (p < 0).any() or not p.sum() > 0:
            raise ValueError("probabilities must be non-negative numbers with a positive sum")
        super().__init__(len(p), seed=seed)
        self.probabilities = p / p.sum()

    def sample(self, mask=None, probability=None) -> np.int64:
        if mask is not None or probability is not None:
            return super().sample(mask=mask, probability=probability)
        return np.int64(self.np_random.choice(self.n, p=self.probabilities))


def brake_weights(levels: tuple[int, int, int], random_brake: float) -> np.ndarray:
    """Probabilities over a steer × accel × brake grid (brake fastest, as `DiscretizeControls`
    orders it) under which a random action presses the brake with probability `random_brake`,
    every brake level above 0 alike, and steer and accel stay uniform.

    Uniform over the 1053 controls, a random action brakes 8 times in 9 at a mean of half
    force, which outweighs the mean accel: a car driven at random stands still.
    """
    n_steer, n_accel, n_brake = levels
    if not 0.0 <= random_brake <= 1.0:
        raise ValueError(f"random_brake is a probability, got {random_brake}")
    if n_brake < 2:
        raise ValueError("random_brake needs at least two brake levels")
    per_brake = np.full(n_brake, random_brake / (n_brake - 1))
    per_brake[0] = 1.0 - random_brake
    return np.tile(per_brake, n_steer * n_accel) / (n_steer * n_accel)


class RandomBrakeSampling(gym.Wrapper):
    """The env's discrete control grid, with `action_space.sample()` braking at the rate
    `random_brake` (see `brake_weights`): for libraries that explore
    through `action_space.sample()`, such as stable-baselines3's DQN (`benchmarks/
    learning_sb3.py` trains it this way); pixeldrive's own DQN weighs its random actions
    itself (`strategy.random_brake`)."""

    def __init__(self, env: gym.Env, levels: tuple[int, int, int], random_brake: float,
                 seed: int | None = None) -> None:
        super().__init__(env)
        weights = brake_weights(levels, random_brake)
        if env.action_space != spaces.Discrete(len(weights)):
            raise ValueError(f"RandomBrakeSampling: the env's action space is "
                             f"{env.action_space}, not Discrete({len(weights)}) of {levels}")
        self.action_space = WeightedDiscrete(weights, seed=seed)


def mirror_action(env: gym.Env, discrete: bool) -> Callable[[np.ndarray], np.ndarray]:
    """How actions of `env` map under a left-right mirror image: steer negated, or for a
    discrete grid, each index to the one with the steer level reflected."""
    if not discrete:
        sign = np.array([-1.0, 1.0, 1.0], np.float32)
        return lambda actions: actions * sign
    try:
        table = env.get_wrapper_attr("mirrored_indices")()
    except AttributeError:
        raise TypeError("a discrete env without a DiscretizeControls wrapper: its actions "
                        "have no known mirror image") from None
    return lambda actions: table[actions]
