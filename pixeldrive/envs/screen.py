"""`pixeldrive/Screen-v0`: any game on the screen as a gymnasium env, in real time.

Observation and action spaces are Race-v0's — `Box(0, 255, (stack, size, size), uint8)` gray
frames, oldest first, and `Box([-1, 0, 0], [1, 1, 1])` (steer, accel, brake) — so an agent
trained in the sim drives a game unchanged. Frames come from `capture`, go through the same
`preprocess_frame` and `FrameStacker` as every source, and actions leave through an `actuation`
backend, as a game profile (`configs/games/*.yaml`) describes.

Time: step `k` nominally starts when the observation of step `k-1` was taken. `step(a)` sends
`a` at once (the start of the step) and takes the next observation at the step's nominal end,
so observations come at a fixed rate and the policy's thinking time is taken out of the step
it acts in, while the previous action stays applied. A call later than `overrun_tolerance`
periods is an overrun: it is counted and reported in `info`, and the schedule restarts from
that moment rather than squeezing the following steps to catch up.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..games import GameProfile, load_profile
from ..reward.sources import RewardLike, RewardSignal, make_reward_source
from ..speed_bar import SpeedHold, paint_speed_bar
from .preprocess import preprocess_frame
from .race import ACTION_HIGH, ACTION_LOW, validate_action
from .stack import FrameStacker

if TYPE_CHECKING:
    from pixeldrive.actuation import XTestKeys
    from pixeldrive.capture import FrameSource, WindowInfo
    from pixeldrive.reward.hud import HudReader

_RATE_WINDOW = 50  # steps in the achieved-rate estimate


class ScreenEnv(gym.Env):
    """A game on the screen, captured, preprocessed, and driven through an actuator.

    Args:
        game: a shipped profile name (`pixeldrive`, `torcs`), a YAML path or a `GameProfile`.
        title: capture this window title instead of the profile's (matched per the profile).
        display: X display name; default `$DISPLAY`.
        source: an open `pixeldrive.capture.FrameSource` to read frames from instead of the
            window or region the profile names (which `close()` leaves open); one that follows
            a window (a `WindowSource`) gets the keyboard focus at each reset.
        actuator: a backend name to use instead of the profile's, or an open `Actuator`
            (which `close()` puts in neutral but leaves open).
        reward: a `pixeldrive.reward.RewardSource` or any callable frame -> reward or
            `RewardSignal`; default the profile's reward section (`make_reward_source`).
        control_hz, max_steps: override the profile's control rate and episode length.
        size, stack: observation frames, as in Race-v0 (128 and 4).
        overrun_tolerance: lateness, in periods, a step absorbs before it counts as an overrun.
        reset_keys: press the profile's reset sequence at every reset.
        render_mode: None or "rgb_array" (the last captured frame).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, game: str | Path | GameProfile = "pixeldrive", *, title: str | None = None,
                 display: str | None = None, source: FrameSource | None = None,
                 actuator: Any = None, reward: RewardLike | None = None, control_hz: float | None = None, max_steps: int | None = None, size: int = 128,
                 stack: int = 4, overrun_tolerance: float = 0.5, reset_keys: bool = True,
                 render_mode: str | None = None) -> None:
        from pixeldrive.capture import require_display

        self.profile = game if isinstance(game, GameProfile) else load_profile(game)
        p = self.profile
        if control_hz is not None and not control_hz > 0:
            raise ValueError(f"ScreenEnv argument control_hz={control_hz!r}: must be positive")
        if size < 16 or stack < 1:
            raise ValueError(f"ScreenEnv arguments size={size}, stack={stack}: need size >= 16 "
                             f"and stack >= 1")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"ScreenEnv argument render_mode={render_mode!r}: None or rgb_array")
        self.period = 1.0 / (control_hz or p.control_hz)
        self.max_steps = max_steps if max_steps is not None else p.max_steps
        self.size, self.stack, self.render_mode = size, stack, render_mode
        self.overrun_tolerance, self.reset_keys = overrun_tolerance, reset_keys
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.period)}
        self.observation_space = spaces.Box(0, 255, (stack, size, size), np.uint8)
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        self._stacker = FrameStacker(stack, size, size)
        self.capture: FrameSource | None = source
        self._owns_capture = source is None
        self.actuator: Any = None
        self._keys: XTestKeys | None = None  # focus and reset keys, opened when first needed
        self._owns_actuator = False
        self._closed = False
        self._frame: Any = None
        self._t_end: float | None = None
        self._stamps: deque[float] = deque(maxlen=_RATE_WINDOW)
        self._steps = self._overruns = self._slow_steps = self._crawl_steps = 0
        self._return = self._capture_ms = 0.0
        self._window_lost = False
        self._hud: HudReader | None = None
        self._hud_frame: Any = None
        self.last_hud: dict[str, int | None] = {}  # the HUD readings of the last frame
        self._mask = p.mask_rects
        self._bar_speed = SpeedHold()  # the speed the profile's speed_bar draws
        if p.hud:
            from pixeldrive.reward.hud import HudReader

            self._hud = HudReader.from_profile(p)
        self._reward = reward if reward is not None else make_reward_source(p.reward, self._hud)
        self.title = title if title is not None else p.window
        try:
            # A given source may need no display at all (a video file, synthetic frames).
            self.display = require_display(display) if source is None else display
            if source is None:
                self._open_capture()
            self._open_actuator(actuator)
        except BaseException:
            self.close()
            raise

    def _open_capture(self) -> None:
        from pixeldrive.capture import ScreenCapture, WindowNotFoundError

        p = self.profile
        try:
            # refresh_every=1: a closed window is noticed at the next grab, not ten grabs later
            # (until then mss would go on reading whatever is now on screen in its place).
            self.capture = ScreenCapture(
                region=p.crop if self.title is not None else p.region, window=self.title,
                display=self.display, match=p.match, refresh_every=1)
        except WindowNotFoundError as exc:
            hint = f" Start the game first: {p.start_hint}" if p.start_hint else ""
            raise WindowNotFoundError(f"{exc}{hint}") from None

    def _open_actuator(self, actuator: Any) -> None:
        from pixeldrive.actuation import Actuator, make_actuator

        if isinstance(actuator, Actuator):
            self.actuator = actuator
            return
        name = actuator or self.profile.actuator
        self.actuator = make_actuator(name, **self.profile.actuator_kwargs(name, self.display))
        self._owns_actuator = True

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        from pixeldrive.capture import WindowClosedError

        self._check_open()
        self.actuator.neutral()
        window = self._window()
        if not self._window_lost and window is not None:
            try:
                self.capture.refresh_window()
            except WindowClosedError:
                self._window_lost = True  # closed between episodes
        if self._window_lost and self._owns_capture:
            # The game may have been restarted: look for its window again, by title.
            if self.capture is not None:
                self.capture.close()
                self.capture = None
            self._open_capture()
        # A source the caller gave is theirs to bring back; its next grab says if it is.
        self._window_lost = False
        window = self._window()
        if self.profile.focus and window is not None:
            self._reset_keys().focus(window.id)
        keys = self.profile.reset.keys
        if self.reset_keys and keys:
            self._reset_keys().tap(keys)
            # the countdown too: nothing the agent does moves the car before it ends, so the
            # episode (and the stuck detector) starts when the car can move
            time.sleep(self.profile.reset.settle + self.profile.reset.countdown)
        if hasattr(self._reward, "reset"):
            self._reward.reset()
        self._steps = self._overruns = self._slow_steps = self._crawl_steps = 0
        self._stamps.clear()
        self._return = 0.0
        frame = self._grab()
        self._reward(frame.image)  # a first frame for sources that compare frames
        self._bar_speed.reset()
        obs = self._stacker.reset(self._observe(frame))
        self._t_end = frame.timestamp
        self._stamps.append(frame.timestamp)
        return obs, self._info(frame, termination=None)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._check_open()
        if self._t_end is None:
            raise RuntimeError("ScreenEnv.step called before reset")
        from pixeldrive.actuation import Controls
        from pixeldrive.capture import CaptureError, WindowClosedError

        steer, accel, brake = validate_action(action)
        sent_at = time.monotonic()
        applied = self.actuator.send(Controls(steer, accel, brake))
        late = sent_at - self._t_end
        overrun = late > self.overrun_tolerance * self.period
        start = sent_at if overrun else self._t_end
        self._overruns += overrun
        self._steps += 1
        timing = {"late_ms": 1000 * late, "overrun": overrun, "action_in_flight":
                  applied.as_array(), "loop_ms": 1000 * (sent_at - self._frame.timestamp)}
        try:
            wait = start + self.period - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            frame = self._grab()
        except (WindowClosedError, CaptureError) as exc:
            # The game is gone: nothing it shows any more comes from our actions.
            self.actuator.neutral()
            reason = "window_closed" if isinstance(exc, WindowClosedError) else "capture_failed"
            info = {**self._info(self._frame, termination=reason), **timing, "error": str(exc)}
            self._t_end = None
            self._window_lost = True
            return self._stacker.observation(), 0.0, False, True, info
        self._t_end = start + self.period
        self._stamps.append(frame.timestamp)
        obs = self._stacker.push(self._observe(frame))
        signal = self._reward(frame.image)
        if not isinstance(signal, RewardSignal):
            signal = RewardSignal(float(signal))
        terminated, reason = bool(signal.terminated), signal.reason
        slow = None if terminated else self._hud_slow(frame)
        if slow is not None:
            terminated, reason = True, slow
        truncated = not terminated and self.max_steps is not None and self._steps >= self.max_steps
        if truncated:
            reason = "time_limit"
        if terminated or truncated:
            self.actuator.neutral()
        self._return += signal.reward
        info = {**self._info(frame, termination=reason), **timing,
                "step_ms": 1000 * (frame.timestamp - start), "reward_info": signal.info}
        return obs, float(signal.reward), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._frame is None:
            return None
        return self._frame.image

    def close(self) -> None:
        """Neutral first, then release the actuator, the reset keys and the capture (unless
        the caller gave it)."""
        if self._closed:
            return
        self._closed = True
        errors: list[BaseException] = []
        releases: list[Callable[[], None]] = [self._release_actuator]
        if self._keys is not None:
            releases.append(self._keys.close)
        if self.capture is not None and self._owns_capture:
            releases.append(self.capture.close)
        for release in releases:
            try:
                release()
            except Exception as exc:
                errors.append(exc)
        if errors:
            raise errors[0]

    # -- helpers ------------------------------------------------------------------------------
    def _release_actuator(self) -> None:
        actuator = self.actuator
        if actuator is None:
            return
        if self._owns_actuator:
            actuator.close()
        else:
            actuator.neutral()

    def _window(self) -> WindowInfo | None:
        """The window the source follows, if it follows one."""
        from pixeldrive.capture import WindowSource

        return self.capture.window if isinstance(self.capture, WindowSource) else None

    def _reset_keys(self) -> XTestKeys:
        if self._keys is None:
            from pixeldrive.actuation import XTestKeys

            self._keys = XTestKeys(self.display, backend="the reset key sequence")
        return self._keys

    def _observe(self, frame: Any) -> np.ndarray:
        """The agent's gray frame of a captured picture, the profile's `mask` blanked (on a
        copy: the HUD reader and the reward read the picture as the game shows it) and its
        `speed_bar` drawn."""
        image = frame.image
        if self._mask:
            image = image.copy()
            for x, y, w, h in self._mask:
                image[y:y + h, x:x + w] = 0
        gray = preprocess_frame(image, self.size)
        bar = self.profile.speed_bar
        if bar is not None:
            speed = self._bar_speed(self._read_hud(frame).get("speed"))
            gray = paint_speed_bar(gray.copy() if gray is image else gray, speed, bar)
        return gray

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("ScreenEnv is closed")

    def _grab(self) -> Any:
        start = time.monotonic()
        frame = self.capture.grab()
        self._capture_ms = 1000 * (time.monotonic() - start)
        self._frame = frame
        return frame

    @property
    def achieved_hz(self) -> float | None:
        """Observations per second over the last steps; None before two."""
        if len(self._stamps) < 2 or self._stamps[-1] <= self._stamps[0]:
            return None
        return (len(self._stamps) - 1) / (self._stamps[-1] - self._stamps[0])

    def _info(self, frame: Any, termination: str | None) -> dict[str, Any]:
        return {
            "steps": self._steps, "termination": termination, "overruns": self._overruns,
            "target_hz": 1.0 / self.period, "achieved_hz": self.achieved_hz,
            "capture_ms": self._capture_ms, "frame_time": frame.timestamp,
            "frame_index": frame.index, "duplicate": frame.duplicate,
            "region": str(frame.region), "return": self._return,
            # what the game's HUD says (speed km/h, lap), where the profile says how to read it
            "hud": self._read_hud(frame),
        }

    def _hud_slow(self, frame: Any) -> str | None:
        """Why the HUD's speed ends the episode, if it does: "stuck" where it has read at most
        the profile's `stuck_speed` for `stuck_steps` steps in a row, "crawling" where it has
        read under `crawl_speed` for `crawl_steps` (unread frames neither count nor break a
        run); else None."""
        r = self.profile.reward
        if (r.stuck_speed is None and r.crawl_speed is None) or self._hud is None:
            return None
        speed = self._read_hud(frame).get("speed")
        if speed is not None:
            stuck = r.stuck_speed is not None and speed <= r.stuck_speed
            crawl = r.crawl_speed is not None and speed < r.crawl_speed
            self._slow_steps = self._slow_steps + 1 if stuck else 0
            self._crawl_steps = self._crawl_steps + 1 if crawl else 0
        if self._slow_steps >= r.stuck_steps:
            return "stuck"
        return "crawling" if self._crawl_steps >= r.crawl_steps else None

    def _read_hud(self, frame: Any) -> dict[str, int | None]:
        if frame is not self._hud_frame:  # once per frame: the stuck rule and info share it
            self.last_hud = self._hud.read(frame.image) if self._hud is not None else {}
            self._hud_frame = frame
        return self.last_hud

    @property
    def steps(self) -> int:
        """Steps taken in the current episode."""
        return self._steps

    @property
    def last_frame(self) -> np.ndarray | None:
        """The last captured picture (HxWx3 RGB, as the game shows it), None before a reset:
        what a scripted driver that reads pixels acts on."""
        return None if self._frame is None else self._frame.image
