"""Declarative training configs: YAML in `configs/`, validated into typed objects.

The fields follow the training language of the declarative RL work the project grew from
(algorithm, critic, num_episodes, discount_factor, num_max_steps, training_interval,
start_training_at, evaluation_samples, soft_target_update_rate, snapshot_interval,
replay_memory, strategy, actor/critic optimizers, target_score), plus the env and network
choices. Everything is checked before anything runs; an error names the file, the field and
the reason.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import (
    Field,
    model_validator,
)

from .agents.registry import ALGORITHMS, PRESETS, algorithm
from .agents.rules import fail
from .config_sections import (
    MIN_PIXEL_SIZE,
    DemonstrationConfig,
    DistributedConfig,
    EnvConfig,
    ForkConfig,
    NetworkConfig,
    OptimizerConfig,
    ReplayConfig,
    StrategyConfig,
    TD3Config,
    _Strict,
)
from .validation import (  # callers import them here too
    ConfigError,
    read_yaml,
    set_dotted,
    validate_model,
)

DISCRETE_ALGORITHMS = tuple(name for name, spec in ALGORITHMS.items() if spec.discrete)
CONTINUOUS_ALGORITHMS = tuple(name for name, spec in ALGORITHMS.items() if not spec.discrete)


class TrainConfig(_Strict):
    algorithm: Literal[tuple(ALGORITHMS)]  # type: ignore[valid-type]  # agents/registry.py
    env: EnvConfig = Field(default_factory=EnvConfig)
    network: NetworkConfig = Field(default_factory=NetworkConfig)
    critic: NetworkConfig | None = None  # required by ddpg/td3: the critic's network
    num_episodes: int = Field(100_000, ge=1)
    num_max_steps: int = Field(3000, ge=1)  # steps per episode before truncation
    # env-step budget of the whole run; 0 with demonstrations: pretrain, evaluate, save
    total_steps: int = Field(300_000, ge=0)
    discount_factor: float = Field(0.99, ge=0.0, le=1.0)
    training_interval: int = Field(4, ge=1)  # env steps per gradient update
    start_training_at: int = Field(5_000, ge=0)  # env steps before the first update
    evaluation_samples: int = Field(20, ge=0)  # episodes per evaluation: each validation track once
    eval_interval: int = Field(25_000, ge=0)  # env steps between evaluations (0: only at end)
    soft_target_update_rate: float | None = Field(None, gt=0.0, le=1.0)  # tau
    target_update_interval: int | None = Field(None, ge=1)  # hard copy every N updates
    snapshot_interval: int = Field(50, ge=1)  # episodes between checkpoints
    # checkpoints kept in the run folder (newest first; `best` and `latest` always stay);
    # null keeps every one (a pixel TD3 checkpoint is ~70 MB with its optimizers)
    keep_checkpoints: int | None = Field(5, ge=1)
    replay_memory: ReplayConfig = Field(default_factory=ReplayConfig)
    strategy: StrategyConfig = Field(default_factory=StrategyConfig)
    optimizer: OptimizerConfig | None = None  # DQN family
    actor_optimizer: OptimizerConfig | None = None  # DDPG/TD3
    critic_optimizer: OptimizerConfig | None = None  # DDPG/TD3
    loss: Literal["huber", "mse"] = "huber"
    clip_grad_norm: float | None = Field(10.0, gt=0.0)
    # the seed paper's stopping rule: stop (converged) when the mean return of the last
    # `target_window` episodes reaches it; the run's result says after how many episodes
    # and env steps
    target_score: float | None = None
    target_window: int = Field(100, ge=1, le=10_000)
    td3: TD3Config = Field(default_factory=TD3Config)  # td3 and fork
    fork: ForkConfig = Field(default_factory=ForkConfig)
    # ddpg/td3: adds w·mean(relu(|u| − 3)²) over the actor's pre-squash outputs u to its loss,
    # so the policy cannot drift deep into tanh/sigmoid saturation, where no gradient of Q
    # reaches it any more and it stays at full lock or a pedal's end
    saturation_penalty: float = Field(0.0, ge=0.0)
    demonstrations: DemonstrationConfig | None = None
    seed: int = 0
    device: str = "cpu"
    num_threads: int | None = Field(None, ge=1, le=256)  # torch CPU threads (None: torch's own)
    tensorboard: bool = True  # TensorBoard event files in the run folder (pixeldrive.scalars)
    wandb: str | None = None  # a W&B project to log the same scalars to (needs wandb)
    distributed: DistributedConfig = Field(default_factory=DistributedConfig)

    @property
    def discrete(self) -> bool:
        return algorithm(self.algorithm).discrete

    @model_validator(mode="after")
    def _consistent(self) -> TrainConfig:
        for name, opt in (("optimizer", self.optimizer), ("actor_optimizer", self.actor_optimizer),
                          ("critic_optimizer", self.critic_optimizer)):
            if opt is not None and opt.decay_steps is not None:
                if opt.final_learning_rate is None:
                    fail(f"{name}.decay_steps", "the step the decay ends needs a decay: set "
                         f"{name}.final_learning_rate too")
                if opt.decay_steps <= self.start_training_at:
                    fail(f"{name}.decay_steps", f"must come after start_training_at "
                         f"({self.start_training_at}), where the decay begins")
        if self.env.grid_share and self.env.start == "grid":
            fail("env.grid_share", "every reset is on the grid already with env.start 'grid'; "
                 "set env.start: random or remove grid_share")
        if self.critic is not None and self.critic.brake_releases_throttle:
            fail("critic.brake_releases_throttle", "the actor's pedals; set it under network")
        for rule in algorithm(self.algorithm).rules:
            rule(self)
        if self.env.obs_type == "pixels" and self.env.size < MIN_PIXEL_SIZE:
            fail("env.size", f"{self.env.size}px frames are smaller than the CNN's receptive "
                 f"field; use at least {MIN_PIXEL_SIZE}")
        if any(h < 1 for h in self.network.state_hidden):
            fail("network.state_hidden", "every layer needs at least 1 unit")
        if self.env.obs_type == "state" and self.env.source != "sim":
            fail("env.obs_type", "the state observation exists only for the built-in sim")
        if self.env.reward != "torcs" and self.env.source != "sim":
            fail("env.reward", "other envs bring their own reward; only the sim's can be chosen")
        if self.env.reward == "estimated" and self.env.camera == "topdown":
            fail("env.reward", "the estimator reads perspective views; use the chase or driver "
                 "camera")
        rm = self.replay_memory
        d = self.demonstrations
        if d is not None and d.steer_only_from and (d.pretrain_td or d.seed_replay):
            fail("demonstrations.steer_only_from", "clones the steer alone of some episodes: "
                 "set pretrain_td and seed_replay to false (a TD loss needs every control)")
        if d is not None and d.view_shift is not None and self.env.obs_type == "state":
            fail("demonstrations.view_shift", "view shifts re-draw image frames; the state "
                 "observation has none (set obs_type: pixels or remove it)")
        if rm.random_flip and self.env.obs_type == "state":
            fail("replay_memory.random_flip", "mirroring flips image pixels; the state "
                 "observation has none (set obs_type: pixels or random_flip: false)")
        if rm.random_shift and self.env.obs_type == "state":
            fail("replay_memory.random_shift", "shifts move image pixels; the state observation "
                 "has none (set it to 0)")
        if rm.mode != "online" and rm.sample_size > rm.memory_size:
            fail("replay_memory.sample_size", f"{rm.sample_size} is more than memory_size "
                 f"{rm.memory_size}")
        return self

    def optimizers(self) -> dict[str, OptimizerConfig]:
        if self.discrete:
            return {"q": self.optimizer or OptimizerConfig()}
        return {"actor": self.actor_optimizer or OptimizerConfig(),
                "critic": self.critic_optimizer or OptimizerConfig(learning_rate=1e-3)}


def validate_config(data: Any, source: str = "<config>") -> TrainConfig:
    """Validate a mapping into a `TrainConfig`, raising `ConfigError` on the first problem."""
    return validate_model(TrainConfig, data, source,
                          "see configs/ for the fields a config can have")


def preset_path(name: str) -> Path:
    """The file of a shipped preset, from the checkout or an installed copy."""
    path = resources.files("pixeldrive.configs").joinpath(f"{name}.yaml")
    return Path(str(path))


def load_config(name_or_path: str | Path, overrides: dict[str, Any] | None = None
                ) -> TrainConfig:
    """Load a preset by name (`dqn`, `td3`, …) or a YAML file, apply dotted overrides, validate."""
    text_path = Path(name_or_path)
    if text_path.suffix in (".yaml", ".yml") or text_path.exists():
        path = text_path
        if not path.exists():
            raise ConfigError(str(path), "(file)", "no such file")
    else:
        path = preset_path(str(name_or_path))
        if not path.exists():
            raise ConfigError(f"--config {name_or_path}", "(name)",
                              f"not a file and not a preset; presets: {', '.join(PRESETS)} "
                              "(or the path of a .yaml file)")
    data = read_yaml(path)
    if data is None:
        data = {}
    return apply_overrides(data, str(path), overrides)


def apply_overrides(data: Any, source: str, overrides: dict[str, Any] | None) -> TrainConfig:
    """Set dotted overrides on a config mapping and validate it; an error caused by an
    override names it, since a bad value given on the command line is not the file's fault."""
    for key, value in (overrides or {}).items():
        if isinstance(data, dict):
            set_dotted(data, key, value)
    try:
        return validate_config(data, source)
    except ConfigError as exc:
        for key, value in (overrides or {}).items():
            if exc.field == key or exc.field.startswith(key + ".") or key.startswith(
                    exc.field + "."):
                raise ConfigError(f"{source} with the override {key}={value!r}", exc.field,
                                  exc.reason) from None
        raise


def dump_config(cfg: TrainConfig) -> str:
    """The resolved config as YAML (every field, defaults included)."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)


def check_device(value: str, what: str = "--device") -> str:
    """`value` if this torch can run on it; otherwise a ValueError naming `what` and the fix."""
    import torch

    try:
        device = torch.device(value)
    except (RuntimeError, ValueError, TypeError):
        raise ValueError(f"{what} {value!r}: not a device; use cpu, cuda or cuda:N (mps on a "
                         "Mac)") from None
    if device.type == "cuda":
        if not torch.cuda.is_available():
            why = ("this torch is a CPU-only build" if torch.version.cuda is None
                   else "no CUDA GPU is visible")
            raise ValueError(f"{what} {value}: {why}; use --device cpu")
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise ValueError(f"{what} {value}: only {torch.cuda.device_count()} CUDA GPU(s) "
                             f"here (cuda:0 to cuda:{torch.cuda.device_count() - 1})")
    elif device.type == "mps":
        if not torch.backends.mps.is_available():
            raise ValueError(f"{what} {value}: MPS is not available here; use --device cpu")
    elif device.type != "cpu":
        raise ValueError(f"{what} {value!r}: pixeldrive runs on cpu, cuda or mps")
    return value
