"""The sections of a training config (`env:`, `network:`, `replay_memory:`, `strategy:`,
optimizers, `demonstrations:`, `td3:`, `fork:`, `distributed:`), each a strict pydantic
model; `pixeldrive.config.TrainConfig` composes them and checks them against each other."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from .track_sets import TRAINING, VALIDATION, check_not_test

MIN_PIXEL_SIZE = 56  # the Mnih encoder's receptive field


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class DiscreteConfig(_Strict):
    steer: int = Field(13, ge=2, le=64)
    accel: int = Field(9, ge=1, le=32)
    brake: int = Field(9, ge=1, le=32)
    # a gym: env whose Box actions are not the car's controls (LunarLanderContinuous): this
    # many evenly spaced levels per dimension, every combination one action (the seed paper
    # splits each of Lunar Lander's two engines into 5: 25 actions)
    bins: int = Field(5, ge=2, le=32)

    @property
    def n_actions(self) -> int:
        return self.steer * self.accel * self.brake


class EnvConfig(_Strict):
    source: str = "sim"  # sim | gym:ENV_ID
    track_seeds: int | str | list[int] = TRAINING.seeds
    # the periodic evaluations, which choose `best`: validation tracks, never the test set's
    eval_track_seeds: int | str | list[int] = VALIDATION.seeds
    difficulty: Literal["easy", "normal", "hard"] = "normal"
    camera: Literal["chase", "driver", "topdown"] = "chase"
    obs_type: Literal["pixels", "state"] = "pixels"
    size: int = Field(128, ge=16, le=512)
    stack: int = Field(4, ge=1, le=16)
    action_repeat: int = Field(5, ge=1, le=50)
    # estimated: the reward (and episode ends) read off the frames by pixeldrive.reward's
    # RewardEstimator, the sim's own reward hidden (it stays in info["true_reward"])
    reward: Literal["torcs", "progress", "estimated"] = "torcs"
    start: Literal["grid", "random"] = "random"
    start_speed: float = Field(0.0, ge=0.0, le=60.0)  # m/s at reset in training (eval: 0)
    # with start "random": the share of training resets on the grid from rest, as eval starts
    grid_share: float = Field(0.0, ge=0.0, le=1.0)
    offroad_grace: int = Field(0, ge=0)
    stuck_steps: int = Field(50, ge=1)
    # rewards (negated) of the step that ends an episode off the road / stuck, in training;
    # evaluation keeps the defaults so returns compare across configs
    offroad_penalty: float = Field(20.0, ge=0.0)
    stuck_penalty: float = Field(20.0, ge=0.0)
    discrete: DiscreteConfig = Field(default_factory=DiscreteConfig)

    @field_validator("track_seeds", "eval_track_seeds", mode="before")
    @classmethod
    def _seeds(cls, v: Any, info: ValidationInfo) -> Any:
        from .sim.seeds import parse_seed_list  # the sim loads only once a config names tracks

        check_not_test(parse_seed_list(v), "trained on" if info.field_name == "track_seeds"
                       else "evaluated on while training (it chooses `best`)")
        return v

    @field_validator("source")
    @classmethod
    def _source(cls, v: str) -> str:
        if v != "sim" and not (v.startswith("gym:") and len(v) > 4):
            raise ValueError("must be 'sim' or 'gym:ENV_ID' (e.g. gym:CarRacing-v3)")
        return v


class NetworkConfig(_Strict):
    width: float = Field(1.0, gt=0.0, le=4.0)  # multiplier on the encoder's channel counts
    features: int = Field(512, ge=8, le=4096)
    hidden: int | None = Field(600, ge=8, le=4096)  # head hidden layer (actor/critic/dueling)
    dueling: bool = False
    batch_norm: bool = False
    share_encoder: bool = True  # actor and critic share one encoder (trained by the critic)
    # ddpg/td3: the actor's throttle is scaled by 1 − brake (and noisy actions capped at it),
    # so braking lifts off the throttle instead of fighting it
    brake_releases_throttle: bool = False
    # the low-dimensional trunk (obs_type: state, or a gym: env with vector observations):
    # one Linear+ReLU per size; under `critic`, the critic's own trunk when it differs
    state_hidden: tuple[int, ...] = Field((300, 600), min_length=1)
    # the pixel encoder's arithmetic: bf16 autocast is 2-3x faster where the CPU has native
    # bf16 (weights stay float32; heads run in float32); auto picks it there, and fp32 where
    # bf16 would be emulated (AVX-512 without avx512_bf16/AMX: 1.5x slower)
    precision: Literal["auto", "fp32", "bf16"] = "auto"


class ReplayConfig(_Strict):
    mode: Literal["buffer", "online", "combined"] = "buffer"
    memory_size: int = Field(100_000, ge=1)
    sample_size: int = Field(32, ge=1, le=4096)
    n_step: int = Field(1, ge=1, le=20)
    # pixels of random shift applied to every sampled image stack (DrQ); 0 = off
    random_shift: int = Field(0, ge=0, le=16)
    # half of every batch as its left-right mirror image (frames flipped, steer reflected): the
    # sim's tracks all turn left, and a mirrored transition teaches the right-hand corner
    random_flip: bool = False


class StrategyConfig(_Strict):
    method: Literal["epsilon_greedy", "ornstein_uhlenbeck", "gaussian"] = "epsilon_greedy"
    epsilon: float = Field(1.0, ge=0.0, le=10.0)
    epsilon_decay_method: Literal["linear", "exponential", "none"] = "linear"
    epsilon_decay: float = Field(1e-5, ge=0.0)
    epsilon_decay_start: int = Field(0, ge=0)
    epsilon_decay_per_step: bool = True
    min_epsilon: float = Field(0.05, ge=0.0, le=10.0)
    theta: float | tuple[float, float, float] = (0.6, 1.0, 1.0)
    mu: float | tuple[float, float, float] = (0.0, 0.5, -0.1)
    sigma: float | tuple[float, float, float] = (0.3, 0.2, 0.05)
    dt: float = Field(1.0, gt=0.0)
    # epsilon_greedy: the probability that a random action brakes (None: uniform over actions)
    random_brake: float | None = Field(None, ge=0.0, le=1.0)
    # epsilon_greedy: hold each random action for n ~ zeta(random_hold) steps (ε-z-greedy)
    random_hold: float | None = Field(None, gt=1.0, le=10.0)
    random_hold_max: int = Field(100, ge=1)
    # ddpg/td3: until the first update, act with uniform random controls instead of the
    # policy plus noise (with random_brake: brake pressed that often, else released), so
    # the critic has seen every steering angle before the actor follows its gradients
    random_start: bool = False
    # ddpg/td3: at each exploring step, with probability brake_pulse × ε, brake at a uniform
    # strength with the throttle released for 1..brake_pulse_steps steps (None: no pulses)
    brake_pulse: float | None = Field(None, gt=0.0, le=1.0)
    brake_pulse_steps: int = Field(20, ge=1, le=1000)

    @model_validator(mode="after")
    def _consistent(self) -> StrategyConfig:
        if self.epsilon_decay_method == "exponential" and not 0 < self.epsilon_decay <= 1:
            raise ValueError("epsilon_decay: an exponential decay is a factor in (0, 1]")
        if self.min_epsilon > self.epsilon:
            raise ValueError("min_epsilon: larger than epsilon")
        for name in ("theta", "sigma"):
            values = getattr(self, name)
            values = values if isinstance(values, tuple) else (values,)
            if any(v < 0 for v in values):
                raise ValueError(f"{name}: must not be negative, got {getattr(self, name)}")
        thetas = self.theta if isinstance(self.theta, tuple) else (self.theta,)
        if self.method == "ornstein_uhlenbeck" and any(t * self.dt >= 2 for t in thetas):
            raise ValueError("theta: theta·dt of 2 or more makes the OU process diverge")
        return self


class OptimizerConfig(_Strict):
    optimizer: Literal["adam", "adamw", "rmsprop", "sgd"] = "adam"
    learning_rate: float = Field(1e-4, gt=0.0, le=1.0)
    weight_decay: float = Field(0.0, ge=0.0)
    # linear decay from learning_rate at the first update to this at decay_steps (default:
    # total_steps), held after; None: constant
    final_learning_rate: float | None = Field(None, gt=0.0, le=1.0)
    decay_steps: int | None = Field(None, ge=1)


class ViewShiftConfig(_Strict):
    """Recovery labels synthesized by re-drawing demonstrated frames off the driver's line
    (`agents.augment.ViewShift`): continuous agents, image frames of a flat-road view."""
    horizon_row: float = Field(..., ge=0.0, lt=1.0)  # fraction of the height from the top
    # the largest sideways offset (the bottom row's shift) and yaw (the whole scene's shift),
    # as fractions of the frame's width
    max_offset: float = Field(0.1, ge=0.0, le=0.5)
    max_yaw: float = Field(0.05, ge=0.0, le=0.5)
    # steer added per unit of offset and of yaw (fractions of the width): back to the line
    steer_per_offset: float = Field(1.0, ge=0.0)
    steer_per_yaw: float = Field(2.0, ge=0.0)


class DemonstrationConfig(_Strict):
    dataset: str  # a dataset folder recorded with `pixeldrive record`
    pretrain_updates: int = Field(2000, ge=0)  # supervised + TD steps before the first env step
    seed_replay: bool = True  # also put the demonstrations into the replay memory
    margin: float = Field(0.8, ge=0.0)  # the DQN family's large-margin imitation loss
    max_episodes: int | None = Field(None, ge=1)
    # the RL loss on the demonstrated transitions during pretraining too (DQfD); false:
    # imitation alone (behaviour cloning), about half the cost per update
    pretrain_td: bool = True
    batch_size: int | None = Field(None, ge=1)  # pretraining batch; default: the replay's
    # DDPG/TD3: keep cloning during RL (TD3+BC): the actor loss becomes
    # −Q/mean|Q| + bc_weight·MSE(actor, demonstrated controls) on a demonstration batch
    bc_weight: float = Field(0.0, ge=0.0)
    view_shift: ViewShiftConfig | None = None  # synthetic recoveries in the cloning batches
    # DDPG/TD3: the cloning loss's weight of each control (steer, accel, brake), scaled to
    # mean 1; "balanced": each weighted by 1 / its variance in the demonstrations, so a
    # steer that varies little counts as much as pedals that vary a lot. None: equal.
    control_weights: Literal["balanced"] | tuple[float, float, float] | None = None
    # DDPG/TD3 cloning: episodes recorded by these controllers (their meta's `controller`, e.g.
    # "game" for a game's own robot) teach the steer alone, their pedals left to the others
    steer_only_from: list[str] = []

    @field_validator("control_weights")
    @classmethod
    def _weights(cls, v: Any) -> Any:
        if isinstance(v, tuple) and (min(v) < 0 or sum(v) <= 0):
            raise ValueError("weights must be ≥ 0 and not all 0")
        return v


class TD3Config(_Strict):
    policy_noise: float = Field(0.2, ge=0.0)
    noise_clip: float = Field(0.5, ge=0.0)
    policy_delay: int = Field(2, ge=1)


class DistributedConfig(_Strict):
    """`pixeldrive train --workers N`: env actors on Ray and one learner (pixeldrive.distributed)."""

    workers: int = Field(0, ge=0, le=1024)  # env actors; 0: the one-process trainer
    publish_interval: int = Field(50, ge=1)  # learner updates between two weight publishes
    segment_steps: int = Field(64, ge=1, le=10_000)  # env steps an actor sends at once


class ForkConfig(_Strict):
    """fork (TD3-FORK): the learned system and reward networks and the forecast's weight."""
    weight: float = Field(0.5, ge=0.0)  # w on the forecast value in the actor loss (0: TD3)
    horizon: int = Field(2, ge=1, le=10)  # model steps forecast (the paper's TD3-FORK: 2)
    # forecast only while the system network's smooth-L1 loss is under this (null: always)
    threshold: float | None = Field(0.02, gt=0.0)
    system_hidden: tuple[int, ...] = Field((400, 300), min_length=1)
    reward_hidden: tuple[int, ...] = Field((256, 256), min_length=1)
    learning_rate: float = Field(3e-4, gt=0.0, le=1.0)  # both models' Adam
