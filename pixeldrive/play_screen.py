"""`pixeldrive play --source screen`: a policy drives a game on the screen through Screen-v0.

The policy is a checkpoint trained in the sim (loaded unchanged: Screen-v0 has Race-v0's
spaces), a random driver (to check a profile end to end), or nobody (`keyboard-passthrough`:
you drive, the loop only watches and measures). `--headless` runs everything on a private
virtual display and, for a profile with a `launch` section, starts the game there. The
command line builds a `ScreenPlayOptions`; `play_screen(options)` runs it.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from itertools import pairwise
from typing import Any, Literal, get_args

import numpy as np

from .episodes import EpisodeStats, Step, run_episode
from .games import GameProfile, load_profile

Policy = Literal["checkpoint", "random", "full-throttle", "road-follower",
                 "keyboard-passthrough"]
POLICIES: tuple[str, ...] = get_args(Policy)
_STATUS_EVERY = 2.0  # seconds between status lines


@dataclass
class EpisodeReport:
    episode: int
    steps: int
    seconds: float
    total_reward: float
    mean_hz: float | None
    loop_p50_ms: float | None
    loop_p99_ms: float | None
    overruns: int
    termination: str | None
    # from the game's HUD where its profile says how to read it (None where it does not)
    laps: int | None = None  # lap-counter increments seen: laps completed
    lap_times: list[float] | None = None  # seconds between them
    max_speed_kmh: float | None = None
    mean_speed_kmh: float | None = None
    off_road_steps: int | None = None  # steps the reward source said the car was off the road
    clean_laps: int | None = None  # laps completed without one off-road step

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ScreenPlayOptions:
    """What `play_screen` drives, with what, and how long (the `play --source screen` options).

    `game` is a shipped profile name, a profile YAML path or a `GameProfile`; `policy` defaults
    to checkpoint when `checkpoint` is given, else random; `actuator`, `title`, `control_hz`
    and `max_steps` override the profile's; `episodes` 0 runs until Ctrl-C; `track_seed` is
    passed to the built-in window a `headless` run starts, `track` to a launched game (a track
    it ships, e.g. g-track-1 for TORCS); `torch_threads` bounds the
    network's CPU threads (None: torch's default).
    """

    game: str | GameProfile = "pixeldrive"
    checkpoint: str | None = None
    policy: Policy | None = None
    headless: bool = False
    episodes: int = 1
    actuator: str | None = None
    device: str = "cpu"
    control_hz: float | None = None
    max_steps: int | None = None
    title: str | None = None
    track_seed: int | str | None = None
    track: str | None = None
    torch_threads: int | None = 1

    def __post_init__(self) -> None:
        if self.episodes < 0:
            raise ValueError(f"--episodes must be 0 (until Ctrl-C) or more, got {self.episodes}")


@contextlib.contextmanager
def game_session(profile: GameProfile, headless: bool, title: str,
                 track_seed: int | str | None = None, track: str | None = None
                 ) -> Iterator[str | None]:
    """Yields the display to use: `$DISPLAY`, or a virtual one with the game started on it."""
    if not headless:
        if track is not None:
            raise ValueError("--track sets up the race of a game that --headless launches; "
                             "without --headless, choose the track in the game yourself")
        yield None
        return
    from pixeldrive.capture import VirtualDisplay

    from .window import launch_window, parse_size, stop_process

    launch = profile.launch
    if launch is None:
        raise ValueError(f"game {profile.name!r} has no `launch` section, so --headless cannot "
                         f"start it on a virtual display; start the game on a display yourself "
                         f"and run without --headless")
    size = (1024, 768)
    if launch.builtin and "--size" in launch.args[:-1]:
        w, h = parse_size(launch.args[launch.args.index("--size") + 1])
        size = (max(w, size[0]), max(h, size[1]))
    if not launch.builtin:
        from .launch import GameLauncher

        with GameLauncher(profile, track=track) as game:
            yield game.display
        return
    if track is not None:
        raise ValueError(f"--track is for games launched from their profile; {profile.name!r} "
                         f"is the built-in window, which takes --track-seed")
    with VirtualDisplay(size=size) as display:
        extra = ["--track-seed", str(track_seed)] if track_seed is not None else []
        proc = launch_window([*launch.args, *extra], title, display.name, launch.timeout,
                             match=profile.match)
        try:
            yield display.name
        finally:
            stop_process(proc)


@dataclass(frozen=True)
class ScreenAgent:
    """A checkpoint that drives from the screen, with the frames and actions it expects."""

    cfg: Any  # its TrainConfig
    agent: Any
    path: Any

    @property
    def size(self) -> int:
        return int(self.cfg.env.size)

    @property
    def stack(self) -> int:
        return int(self.cfg.env.stack)

    @property
    def discrete(self) -> Any:
        """The discretization of a DQN-family agent, None for a continuous one."""
        return self.cfg.env.discrete if self.cfg.discrete else None


def load_screen_agent(checkpoint: str, device: str = "cpu", torch_threads: int | None = 1
                      ) -> ScreenAgent:
    """A checkpoint's agent, refused unless it sees pixels (the screen has no state vector)."""
    import torch

    from .saved import load_agent

    if torch_threads:
        torch.set_num_threads(torch_threads)
    cfg, agent, path = load_agent(checkpoint, device)
    if cfg.env.obs_type != "pixels":
        raise ValueError(f"checkpoint {path} observes the sim's state vector; only a pixel "
                         f"agent can drive from the screen")
    return ScreenAgent(cfg, agent, path)


def open_screen_env(profile: GameProfile, options: ScreenPlayOptions, display: str | None,
                    agent: ScreenAgent | None, *, actuator: Any = None, source: Any = None,
                    render_mode: str | None = None) -> tuple[Any, Any]:
    """(the ScreenEnv, the env a policy acts on): frames sized for `agent` (128, stack 4
    without one), a discrete agent's grid over the controls; `source` a FrameSource to read
    instead of the game window."""
    from .envs.screen import ScreenEnv
    from .envs.wrappers import DiscretizeControls

    size, stack = (agent.size, agent.stack) if agent is not None else (128, 4)
    screen = ScreenEnv(profile, title=options.title, display=display,
                       actuator=actuator or options.actuator, source=source,
                       control_hz=options.control_hz, max_steps=options.max_steps, size=size,
                       stack=stack, render_mode=render_mode)
    d = agent.discrete if agent is not None else None
    env = screen if d is None else DiscretizeControls(screen, d.steer, d.accel, d.brake)
    return screen, env


def make_policy(kind: str, env: Any, agent: Any, seed: int = 0
                ) -> Callable[[np.ndarray], Any]:
    """The action function of a `Policy` on the screen env `env` (wrapped or not)."""
    if kind == "checkpoint":
        return agent.greedy()
    if kind == "random":
        rng = np.random.default_rng(seed)
        space = env.action_space
        # Hold each random action for a few steps: per-step noise only jitters in place.
        state = {"action": None, "left": 0}

        def random_policy(obs: np.ndarray) -> np.ndarray:
            if state["left"] <= 0:
                state["action"] = rng.uniform(space.low, space.high).astype(np.float32)
                state["left"] = int(rng.integers(3, 10))
            state["left"] -= 1
            return state["action"]
        return random_policy
    if kind == "road-follower":
        return _road_follower(env.unwrapped)
    if kind == "full-throttle":
        # the baseline any driver must beat: accelerator down, wheel straight, no brake
        return lambda obs: np.array([0.0, 1.0, 0.0], np.float32)
    return lambda obs: np.zeros(3, np.float32)


def _road_follower(screen: Any) -> Callable[[np.ndarray], Any]:
    """The profile's scripted pixel driver: it reads the captured picture and the HUD speed,
    never the stacked observation (a teacher for cloning, and a baseline)."""
    from .road_follower import RoadFollower

    cfg = screen.profile.road_follower
    if cfg is None:
        raise ValueError(f"game {screen.profile.name!r} has no `road_follower` section, so "
                         f"--policy road-follower cannot drive it")
    driver = RoadFollower(cfg)

    def act(obs: np.ndarray) -> np.ndarray:
        if screen.steps == 0:
            driver.reset()  # a new episode
        speed = screen.last_hud.get("speed")
        return driver.act(screen.last_frame, None if speed is None else float(speed))[0]
    return act


def play_screen(options: ScreenPlayOptions, log: Callable[[str], Any] = print,
                on_episode: Callable[[EpisodeReport], Any] | None = None
                ) -> list[EpisodeReport]:
    """Drive `options.game` with a policy for `options.episodes` episodes (0: until Ctrl-C).

    Every episode's report is logged, passed to `on_episode` as it ends, and returned; Ctrl-C ends the run after putting the
    actuator in neutral, returning the episodes completed so far.
    """
    o = options
    checkpoint, headless, actuator, track_seed = o.checkpoint, o.headless, o.actuator, o.track_seed
    profile = o.game if isinstance(o.game, GameProfile) else load_profile(o.game)
    kind = o.policy or ("checkpoint" if checkpoint else "random")
    if kind == "checkpoint" and not checkpoint:
        raise ValueError("--policy checkpoint needs --checkpoint PATH (or `pretrained`)")
    if kind != "checkpoint" and checkpoint:
        raise ValueError(f"--checkpoint is only used with --policy checkpoint, not {kind}")
    if kind == "keyboard-passthrough":
        if headless:
            raise ValueError("--policy keyboard-passthrough needs you at the keyboard of the "
                             "game's display; it cannot run --headless")
        actuator = "null"
    loaded = None
    if kind == "checkpoint":
        loaded = load_screen_agent(str(checkpoint), o.device, o.torch_threads)
        log(f"agent: {loaded.cfg.algorithm} from {loaded.path}")
    window_title = o.title or profile.window
    with game_session(profile, headless, window_title or "", track_seed, o.track) as display:
        screen, env = open_screen_env(profile, o, display, loaded, actuator=actuator)
        try:
            act = make_policy(kind, env, loaded and loaded.agent)
            log(f"driving {profile.name} ({screen.capture!r}) with {kind} through "
                f"{screen.actuator!r} at {1 / screen.period:g} Hz; Ctrl-C stops")
            if kind == "keyboard-passthrough":
                log("drive with the keyboard in the game window; the loop only watches")
            return _run(env, screen, act, o.episodes, log, on_episode)
        finally:
            env.close()


class HudStats:
    """An episode's laps, lap times and speeds from the HUD readings in each step's info.

    The lap counter's first reading of 1 or more is the lap the car is on when the figures
    start (TORCS counts 0 on the grid and 1 once the car crosses the line), so laps completed
    are the increments after it; a new count is believed once it has read the same for
    `stable` steps in a row and is one more than the last, so a misread digit adds nothing.
    """

    def __init__(self, stable: int = 3) -> None:
        self.stable = stable
        self.speeds: list[float] = []
        self.lap_marks: list[float] = []  # times the counter moved on, the first included
        self.off_road = 0
        self.clean_laps = 0
        self._off_this_lap = False
        self._lap: int | None = None
        self._candidate: tuple[int, int] | None = None  # (value, steps seen)
        self.has_laps = self.has_speed = self.has_off_road = False

    def add(self, info: dict[str, Any], t: float) -> None:
        hud = info.get("hud") or {}
        self.has_speed |= "speed" in hud
        self.has_laps |= "lap" in hud
        if hud.get("speed") is not None:
            self.speeds.append(float(hud["speed"]))
        reward_info = info.get("reward_info") or {}
        if "off_road" in reward_info:
            self.has_off_road = True
            self.off_road += bool(reward_info["off_road"])
            self._off_this_lap |= bool(reward_info["off_road"])
        lap = hud.get("lap")
        if lap is None or lap < 1:
            self._candidate = None
            return
        seen = self._candidate[1] + 1 if self._candidate and self._candidate[0] == lap else 1
        self._candidate = (lap, seen)
        if seen < self.stable:
            return
        if self._lap is None or lap == self._lap + 1:
            if self._lap is not None and not self._off_this_lap:
                self.clean_laps += 1
            self._lap = lap
            self._off_this_lap = False
            self.lap_marks.append(t)

    def fields(self) -> dict[str, Any]:
        laps = max(0, len(self.lap_marks) - 1) if self.has_laps else None
        times = [round(b - a, 2) for a, b in pairwise(self.lap_marks)]
        speeds = self.speeds if self.has_speed else None
        return {
            "laps": laps, "lap_times": times if self.has_laps else None,
            "max_speed_kmh": max(speeds) if speeds else None,
            "mean_speed_kmh": round(float(np.mean(speeds)), 1) if speeds else None,
            "off_road_steps": self.off_road if self.has_off_road else None,
            "clean_laps": self.clean_laps if self.has_off_road and self.has_laps else None,
        }


class _EpisodeWatch:
    """What a screen episode is followed by besides `EpisodeStats`: the HUD's figures, each
    step's loop time, and a status line every `_STATUS_EVERY` seconds."""

    def __init__(self, episode: int, log: Callable[[str], Any]) -> None:
        self.episode, self.log = episode, log
        self.hud = HudStats()
        self.loops: list[float] = []
        self.last_status = time.monotonic()

    def __call__(self, step: Step, stats: EpisodeStats) -> None:
        info = step.info
        self.hud.add(info, info["frame_time"])
        self.loops.append(info["loop_ms"])
        now = time.monotonic()
        if now - self.last_status >= _STATUS_EVERY:
            self.last_status = now
            loops, hz = self.loops, info["achieved_hz"]
            self.log(f"  episode {self.episode} step {stats.steps}: {hz or 0:.1f} fps (target "
                     f"{info['target_hz']:g}), loop p50 {np.percentile(loops, 50):.1f} ms "
                     f"p99 {np.percentile(loops, 99):.1f} ms, capture "
                     f"{info['capture_ms']:.1f} ms, overruns {info['overruns']}, "
                     f"return {stats.total_reward:.1f}")


def _run(env: Any, screen: Any, act: Callable[[np.ndarray], Any], episodes: int,
         log: Callable[[str], Any], on_episode: Callable[[EpisodeReport], Any] | None
         ) -> list[EpisodeReport]:
    reports: list[EpisodeReport] = []
    episode = 0
    try:
        while episodes == 0 or episode < episodes:
            episode += 1
            watch = _EpisodeWatch(episode, log)
            stats = run_episode(env, act, episode=episode, on_step=watch, timed=True)
            info, steps, total = stats.info, stats.steps, stats.total_reward
            report = EpisodeReport(
                episode, steps, float(stats.seconds or 0.0), total, info["achieved_hz"],
                float(np.percentile(watch.loops, 50)), float(np.percentile(watch.loops, 99)),
                info["overruns"], info["termination"], **watch.hud.fields())
            reports.append(report)
            if on_episode is not None:
                on_episode(report)
            why = f" ({info['error']})" if "error" in info else ""
            log(f"episode {episode}: {steps} steps in {report.seconds:.1f} s, return "
                f"{total:.1f}, {report.mean_hz or 0:.1f} fps, loop p50 {report.loop_p50_ms:.1f} "
                f"ms p99 {report.loop_p99_ms:.1f} ms, overruns {report.overruns}, end: "
                f"{report.termination}{why}" + (f", laps {report.laps}" if report.laps is not None
                                                else "")
                + (f", top speed {report.max_speed_kmh:.0f} km/h" if report.max_speed_kmh
                   is not None else ""))
            if report.termination in ("window_closed", "capture_failed"):
                break
    except KeyboardInterrupt:
        screen.actuator.neutral()
        log(f"interrupted after {len(reports)} complete episodes; controls released")
    return reports
