"""`pixeldrive record --source screen`: a driver on a game's screen, recorded into a dataset.

The frames stored are the ScreenEnv's observations (the gray frames an agent sees, each once);
the controls stored are the driver's commands, or with `label` another driver's answer on the
same frame (DAgger: an agent drives, the game profile's road follower says what it would have
done). With `controller` "game" the game's own driver drives (the profile's
`launch.game_driver_edits` put it in the car, our actuator sends nothing) and the controls
stored are the ones its HUD draws (`control_gauge`). `disturb` puts drifting noise on the
executed controls only, so a scripted teacher's dataset shows recoveries. Screen episodes are
long and real-time, so a recording is sized in seconds or steps as well as in episodes
(`RecordingBudget`). The game, the window and the
agent's frames are set up as `play --source screen` sets them (`game_session`,
`open_screen_env`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

from .data import DatasetWriter, EpisodeSummary, RecordingBudget, record, writer_for_env
from .episodes import Controller
from .games import GameProfile, load_profile
from .play_screen import (
    ScreenAgent,
    ScreenPlayOptions,
    game_session,
    load_screen_agent,
    make_policy,
    open_screen_env,
)

ScreenController = Literal["road-follower", "agent", "random", "game"]
SCREEN_CONTROLLERS: tuple[str, ...] = ("road-follower", "agent", "random", "game")
SCREEN_LABELS: tuple[str, ...] = ("road-follower",)
# `play`'s policy behind each controller name `record` takes
_POLICY = {"road-follower": "road-follower", "agent": "checkpoint", "random": "random"}


@dataclass(frozen=True)
class ScreenRecordOptions:
    """What `record_screen` records: `session` says which game, how it is started and the
    agent's checkpoint, as for `play --source screen` (its `episodes` and `policy` are not
    used); `controller` drives, `label` (if any) gives the stored controls; `episodes` and/or
    `steps`/`seconds` size the recording (at least one); `disturb` the executed controls'
    noise deviations (steer, accel, brake)."""

    out: str
    session: ScreenPlayOptions = field(default_factory=ScreenPlayOptions)
    controller: ScreenController = "road-follower"
    label: str | None = None
    disturb: tuple[float, float, float] | None = None
    episodes: int | None = None
    steps: int | None = None
    seconds: float | None = None
    seed: int = 0
    force: bool = False
    raw: bool = False

    def __post_init__(self) -> None:
        if self.controller not in SCREEN_CONTROLLERS:
            raise ValueError(f"--controller {self.controller}: a screen recording is driven by "
                             f"one of {', '.join(SCREEN_CONTROLLERS)}")
        if self.label is not None and self.label not in SCREEN_LABELS:
            raise ValueError(f"--label {self.label}: a screen recording is labelled by "
                             f"{', '.join(SCREEN_LABELS)}")
        if (self.controller == "agent") != (self.session.checkpoint is not None):
            raise ValueError("--controller agent needs --checkpoint PATH, and --checkpoint is "
                             "used only with --controller agent")
        if self.controller == "game" and (self.label is not None or self.disturb is not None):
            raise ValueError("--controller game: the game's own driver drives and its HUD "
                             "gives the controls stored; --label and --disturb do not apply")
        if self.label is not None and self.label == self.controller:
            raise ValueError(f"--label {self.label} while {self.label} drives stores what it "
                             "does anyway; leave --label out")
        if self.episodes is None and self.steps is None and self.seconds is None:
            raise ValueError("a screen recording needs --episodes, --seconds or --steps")
        if self.episodes is not None and self.episodes < 1:
            raise ValueError(f"--episodes must be at least 1, got {self.episodes}")
        if self.steps is not None and self.steps < 1:
            raise ValueError(f"--steps must be at least 1, got {self.steps}")
        if self.seconds is not None and not self.seconds > 0:
            raise ValueError(f"--seconds must be positive, got {self.seconds}")


@dataclass
class ScreenRecording:
    """An open screen recording: the env the driver acts on (disturbance, discretization and
    budget wrapped around the ScreenEnv), the driver, the labeller, the dataset writer."""

    options: ScreenRecordOptions
    screen: Any  # the ScreenEnv
    env: Any
    controller: Controller
    label: Controller | None
    writer: DatasetWriter
    budget: RecordingBudget | None
    meta: dict[str, Any]

    def run(self, on_step: Callable[[int, int], None] | None = None,
            on_episode: Callable[[EpisodeSummary], None] | None = None
            ) -> list[EpisodeSummary]:
        """Record until the episodes or the budget are done; see `pixeldrive.data.record`."""
        o = self.options
        return record(self.env, self.controller, o.episodes, self.writer, seed=o.seed,
                      raw=o.raw, meta=self.meta, label=self.label, on_step=on_step,
                      on_episode=on_episode, budget=self.budget)


@contextlib.contextmanager
def screen_recording(options: ScreenRecordOptions, *, source: Any = None,
                     log: Callable[[str], Any] = print) -> Iterator[ScreenRecording]:
    """Starts the game (headless: on its own display), opens the env, the drivers and the
    dataset, and closes them all at the end, the actuator in neutral first.

    `source` is a `pixeldrive.capture.FrameSource` to read instead of the game's window (no
    game is started then): synthetic frames, a video.
    """
    o, s = options, options.session
    profile = s.game if isinstance(s.game, GameProfile) else load_profile(s.game)
    if "road-follower" in (o.controller, o.label) and profile.road_follower is None:
        raise ValueError(f"game {profile.name!r} has no `road_follower` section, so the road "
                         "follower cannot drive or label it")
    if o.controller == "game":
        profile, s = _game_driver(profile, s)
    agent: ScreenAgent | None = None
    if s.checkpoint is not None:
        agent = load_screen_agent(s.checkpoint, s.device, s.torch_threads)
        log(f"agent: {agent.cfg.algorithm} from {agent.path}")
    session = contextlib.nullcontext(None) if source is not None else game_session(
        profile, s.headless, s.title or profile.window or "", s.track_seed, s.track)
    with session as display:
        screen, env = open_screen_env(profile, s, display, agent, source=source,
                                      render_mode="rgb_array" if o.raw else None)
        try:
            env = _wrap(env, screen, o)
            budget = env if isinstance(env, RecordingBudget) else None
            controller = (_gauge_reader(profile, screen) if o.controller == "game" else
                          make_policy(_POLICY[o.controller], env, agent and agent.agent, o.seed))
            label = _labeller(o.label, env, agent)
            writer = writer_for_env(
                o.out, env, source="screen", force=o.force, game_profile=profile.name,
                rewards=f"screen: {profile.reward.source}",
                preprocessing={"capture": "the game window" if source is None
                               else type(source).__name__, "crop": profile.crop,
                               "frames": f"gray {screen.size}x{screen.size}, preprocess_frame",
                               "raw": "the captured RGB picture" if o.raw else None})
            meta = {"controller": o.controller, "checkpoint": s.checkpoint, "label": o.label,
                    "disturbance": None if o.disturb is None else list(o.disturb),
                    "game": profile.name, "track": s.track, "control_hz": 1 / screen.period,
                    # frames drawn with the HUD's speed bar: `dataset relabel` leaves them be
                    "speed_bar": (None if profile.speed_bar is None
                                  else profile.speed_bar.model_dump(mode="json"))}
            with writer:
                log(f"recording {profile.name} ({screen.capture!r}) driven by {o.controller}"
                    + (f", labelled by {o.label}" if o.label else "")
                    + f" at {1 / screen.period:g} Hz into {o.out}")
                yield ScreenRecording(o, screen, env, controller, label, writer, budget, meta)
        finally:
            env.close()  # the ScreenEnv below every wrapper: neutral, then released


def _game_driver(profile: GameProfile, session: ScreenPlayOptions
                 ) -> tuple[GameProfile, ScreenPlayOptions]:
    """The profile and session for a recording the game's own driver drives: its
    `game_driver_edits` applied after the launch edits, and our actuator sending nothing."""
    import dataclasses

    if profile.control_gauge is None:
        raise ValueError(f"--controller game: game {profile.name!r} has no `control_gauge` "
                         "section, so the controls its driver uses cannot be read off the HUD")
    launch = profile.launch
    if session.headless and launch is not None:
        if not launch.game_driver_edits:
            raise ValueError(f"--controller game: game {profile.name!r} has no "
                             "`launch.game_driver_edits` that put its own driver in the car")
        launch = launch.model_copy(update={"edits": [*launch.edits,
                                                     *launch.game_driver_edits]})
        profile = profile.model_copy(update={"launch": launch})
    return profile, dataclasses.replace(session, game=profile, actuator="null")


def _gauge_reader(profile: GameProfile, screen: Any) -> Controller:
    """The controls the HUD draws on the picture the observation was made from."""
    from .reward.control_gauge import ControlGauge

    gauge = ControlGauge(profile.control_gauge)  # type: ignore[arg-type]
    return lambda obs: gauge.read(screen.last_frame)


def _wrap(env: Any, screen: Any, o: ScreenRecordOptions) -> Any:
    """The disturbance (on the continuous controls, under any discretization) and the budget."""
    from .envs.wrappers import ControlDisturbance, DiscretizeControls

    if o.disturb is not None:
        if isinstance(env, DiscretizeControls):  # the grid goes back on top of the noise
            env = DiscretizeControls(ControlDisturbance(screen, o.disturb, seed=o.seed),
                                     *env.shape)
        else:
            env = ControlDisturbance(env, o.disturb, seed=o.seed)
    if o.steps is not None or o.seconds is not None:
        env = RecordingBudget(env, steps=o.steps, seconds=o.seconds)
    return env


def _labeller(label: str | None, env: Any, agent: ScreenAgent | None) -> Controller | None:
    """The driver whose answers are stored, as an action of `env` (a discrete agent's env:
    the nearest index), or None."""
    if label is None:
        return None
    teacher = make_policy(_POLICY[label], env, None)
    if agent is not None and agent.discrete is not None:
        return lambda obs: env.get_wrapper_attr("index_of")(teacher(obs))
    return teacher
