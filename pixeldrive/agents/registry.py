"""Every algorithm pixeldrive trains, one `AlgorithmSpec` line each: the config's allowed
`algorithm` names, their checks, the shipped presets, the CLI's help and `make_agent` all read
this table. Adding an algorithm: its agent module, its preset YAML and one line here.

Torch-free (the agent class is named, imported on first use), so `config.py` validates a config
without loading torch."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .rules import (
    ACTOR_CRITIC,
    DQN_FAMILY,
    Rule,
    discrete_actions,
    dueling_head,
    hard_or_soft_target,
)

if TYPE_CHECKING:
    from .base import Agent


@dataclass(frozen=True)
class AlgorithmSpec:
    """One algorithm: `name` as a config's `algorithm` says it; `agent` the class that runs it
    as `module:Class` inside `pixeldrive.agents`; `discrete` whether it picks one of
    `env.discrete`'s actions (a DQN) or outputs continuous controls (an actor-critic); `rules`
    the config checks it needs, run in order; `presets` the shipped presets besides the one
    named after it."""

    name: str
    agent: str
    discrete: bool
    rules: tuple[Rule, ...]
    presets: tuple[str, ...] = ()

    def agent_class(self) -> type[Agent]:
        module, cls = self.agent.split(":")
        return getattr(importlib.import_module(f"pixeldrive.agents.{module}"), cls)


ALGORITHMS: dict[str, AlgorithmSpec] = {spec.name: spec for spec in (
    AlgorithmSpec("dqn", "dqn:DQNAgent", discrete=True, rules=DQN_FAMILY),
    AlgorithmSpec("ddqn", "dqn:DQNAgent", discrete=True, rules=DQN_FAMILY),
    AlgorithmSpec("d3qn", "dqn:DQNAgent", discrete=True,
                  rules=(discrete_actions, dueling_head, hard_or_soft_target)),
    AlgorithmSpec("ddpg", "ddpg:DDPGAgent", discrete=False, rules=ACTOR_CRITIC,
                  presets=("ddpg-state",)),
    AlgorithmSpec("td3", "td3:TD3Agent", discrete=False, rules=ACTOR_CRITIC,
                  presets=("td3-imitation", "torcs-imitation")),
    AlgorithmSpec("fork", "fork:FORKAgent", discrete=False, rules=ACTOR_CRITIC),
)}

# the presets, each algorithm's own first, then the variants, in the table's order
PRESETS: tuple[str, ...] = (*ALGORITHMS, *(p for spec in ALGORITHMS.values()
                                           for p in spec.presets))
DEFAULT_PRESET = "d3qn"


def algorithm(name: str) -> AlgorithmSpec:
    """The spec of an algorithm `TrainConfig` has accepted."""
    return ALGORITHMS[name]
