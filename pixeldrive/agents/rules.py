"""The config checks that depend on the algorithm: what a discrete-action (DQN family) or a
continuous-action (actor-critic) agent can be configured with. Each `AlgorithmSpec` in
`registry.py` lists the rules its config must pass; `TrainConfig` runs them in order, the first
broken one is the error. Torch-free, so validating a config never loads torch."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NoReturn

if TYPE_CHECKING:
    from ..config import TrainConfig

Rule = Callable[["TrainConfig"], None]


def fail(field: str, why: str) -> NoReturn:
    """Refuse a config: `validation.validate_model` turns this into the `ConfigError` for
    `field`."""
    raise ValueError(f"{field}: {why}")


def discrete_actions(cfg: TrainConfig) -> None:
    """An agent that picks one of env.discrete's actions, with epsilon-greedy exploration and
    one Q network (no actor, no critic)."""
    alg = cfg.algorithm
    if cfg.demonstrations and cfg.demonstrations.bc_weight:
        fail("demonstrations.bc_weight", f"cloning during RL is for ddpg/td3; {alg} "
             "imitates through its margin loss in pretraining")
    for name in ("control_weights", "view_shift", "steer_only_from"):
        if cfg.demonstrations and getattr(cfg.demonstrations, name):
            fail(f"demonstrations.{name}", f"clones continuous controls (ddpg/td3); {alg} "
                 "imitates through its margin loss over discrete actions: remove it")
    if cfg.network.brake_releases_throttle:
        fail("network.brake_releases_throttle", f"for ddpg/td3's actor; {alg}"
             " picks from env.discrete's actions")
    if cfg.critic is not None:
        fail("critic", f"{alg} has no critic network; remove the section")
    if cfg.strategy.method != "epsilon_greedy":
        fail("strategy.method", f"{cfg.strategy.method} noise is for continuous "
             f"actions; {alg} needs epsilon_greedy")
    if cfg.strategy.epsilon > 1:
        fail("strategy.epsilon", "epsilon-greedy takes a probability, at most 1")
    if cfg.strategy.random_brake is not None and cfg.env.discrete.brake < 2:
        fail("strategy.random_brake", "env.discrete has one brake level; nothing to weigh")
    if cfg.actor_optimizer or cfg.critic_optimizer:
        fail("actor_optimizer", f"{alg} takes `optimizer`, not actor/critic ones")
    if cfg.strategy.random_start:
        fail("strategy.random_start", f"{alg}'s epsilon-greedy already acts "
             "at random at the start (epsilon 1)")
    if cfg.strategy.brake_pulse is not None:
        fail("strategy.brake_pulse", "pulses the brake of continuous controls; for "
             f"{alg} weigh its random actions with strategy.random_brake")
    if cfg.saturation_penalty:
        fail("saturation_penalty", f"{alg} has no actor to saturate")


def dueling_head(cfg: TrainConfig) -> None:
    """The dueling double DQN is defined by its head."""
    if not cfg.network.dueling:
        fail("network.dueling", f"{cfg.algorithm} is the dueling double DQN: dueling must be "
             "true")


def hard_or_soft_target(cfg: TrainConfig) -> None:
    """A discrete agent's target network follows by copies or by Polyak averaging."""
    if cfg.target_update_interval is None and cfg.soft_target_update_rate is None:
        fail("target_update_interval", "set it or soft_target_update_rate")


def continuous_actions(cfg: TrainConfig) -> None:
    """An actor-critic agent on continuous controls, exploring with action noise."""
    alg = cfg.algorithm
    if cfg.critic is None:
        fail("critic", f"{alg} needs a critic network section")
    if cfg.strategy.method == "epsilon_greedy":
        fail("strategy.method", f"epsilon_greedy picks discrete actions; {alg} "
             "needs ornstein_uhlenbeck or gaussian")
    if cfg.optimizer is not None:
        fail("optimizer", f"{alg} takes actor_optimizer and critic_optimizer")
    if cfg.strategy.random_brake is not None and not cfg.strategy.random_start:
        fail("strategy.random_brake", "weighs random actions: for "
             f"{alg} those of strategy.random_start (set it true), or set "
             "the brake noise's mu instead")
    if cfg.strategy.random_hold is not None:
        fail("strategy.random_hold", "holds epsilon-greedy's random actions; "
             f"{alg}'s OU noise is already correlated in time")
    if cfg.network.dueling:
        fail("network.dueling", "dueling heads are for the DQN family")
    if cfg.soft_target_update_rate is None and cfg.target_update_interval is None:
        fail("soft_target_update_rate", "set it (e.g. 0.005) or target_update_interval")


DQN_FAMILY: tuple[Rule, ...] = (discrete_actions, hard_or_soft_target)
ACTOR_CRITIC: tuple[Rule, ...] = (continuous_actions,)
