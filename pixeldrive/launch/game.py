"""`GameLauncher`: a game started from nothing on its own virtual display, from its profile.

The profile's `launch` section says everything game-specific: the programs it needs (and how
to install them), a private HOME filled by the game's own first-start script, config-file
edits with `{track}`/`{laps}`-style placeholders, the environment, the keys from its first
window to a race and, in `reset`, the restart keys and the countdown before the car can move.
Here is only the order of things and the clean-up: the game runs in its own process group
(killed as a whole), dies with this process (PR_SET_PDEATHSIG), and `stop()` also runs at
exit and on SIGTERM, so neither the game nor its Xvfb outlives the run.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import glob
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import Any

from ..games import GameProfile, KeyPress, LaunchConfig, TracksConfig, load_profile
from .params import ParamEdit, ParamsError, apply_edits

_PR_SET_PDEATHSIG = 1
_STOP_TIMEOUT = 5.0


class LaunchError(RuntimeError):
    """The game cannot be launched: missing program, unknown track, no window, ..."""


def _die_with_parent() -> None:
    # Runs in the child between fork and exec: a game whose launcher was SIGKILLed goes too.
    with contextlib.suppress(Exception):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def check_installed(launch: LaunchConfig, game: str) -> None:
    """Raise `LaunchError` with the install hint when a program or file `requires` is missing."""
    for need in launch.requires:
        found = Path(need).exists() if "/" in need else shutil.which(need) is not None
        if not found:
            hint = f"; install it: {launch.install_hint}" if launch.install_hint else ""
            raise LaunchError(f"{game} is not installed ({need} not found){hint}")


def available_tracks(tracks: TracksConfig) -> dict[str, str]:
    """Track name → category (its folder's parent), for every folder `tracks.glob` matches."""
    found = {}
    for path in sorted(glob.glob(tracks.glob)):
        p = Path(path)
        if p.is_dir():
            found.setdefault(p.name, p.parent.name)
    return found


def resolve_track(tracks: TracksConfig, name: str | None, game: str) -> tuple[str, str]:
    """(track, category) for `name` (the profile's default when None), or `LaunchError`
    listing the valid names."""
    track = name or tracks.default
    found = available_tracks(tracks)
    if track not in found:
        valid = ", ".join(sorted(found)) or f"none (nothing matches {tracks.glob})"
        raise LaunchError(f"{game} has no track {track!r}; valid tracks: {valid}")
    return track, found[track]


def fill(text: str, values: dict[str, str]) -> str:
    """`text` with each `{name}` replaced by `values[name]` (other braces left alone)."""
    for name, value in values.items():
        text = text.replace("{" + name + "}", value)
    return text


def prepare_home(launch: LaunchConfig, home: Path, values: dict[str, str],
                 env: dict[str, str]) -> None:
    """Run the setup steps in `home` (once: a filled home is reused) and apply the edits."""
    marker = home / ".pixeldrive-setup-done"
    if not marker.exists():
        for step in launch.setup:
            argv = [fill(a, values) for a in step.command]
            cwd = fill(step.cwd, values) if step.cwd else str(home)
            done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
            if done.returncode != 0:
                raise LaunchError(f"game setup {argv} failed (status {done.returncode}): "
                                  f"{(done.stderr or done.stdout).strip()[-2000:]}")
        marker.write_text("")
    by_file: dict[Path, list[ParamEdit]] = {}
    for e in launch.edits:
        path = Path(fill(e.file, values))
        path = path if path.is_absolute() else home / path
        value = None if e.value is None else fill(e.value, values)
        by_file.setdefault(path, []).append(ParamEdit(
            fill(e.section, values), e.attribute, value, e.kind, e.remove))
    for path, edits in by_file.items():
        if not path.exists():
            raise LaunchError(f"config file {path} to edit does not exist (did the setup "
                              f"steps create it?)")
        try:
            apply_edits(path, edits)
        except ParamsError as exc:
            raise LaunchError(str(exc)) from None


class GameLauncher:
    """Start a profile's game headless, restart its race, stop it.

    Args:
        profile: a `GameProfile` (or a shipped name / YAML path) with a `launch` section.
        track: the track (validated against the game's `launch.tracks`); None: its default.
        vars: placeholder values over the profile's `launch.vars` (e.g. {"laps": 5}).
        home: the game's HOME for `home: private`; None: a temporary folder, removed at stop.
        display: an X display to use instead of starting a private Xvfb.

    Use as a context manager, or call `start()` and `stop()`. After `start()` (and after
    `restart()`) the race is running and `ready_at` is the `time.monotonic()` moment from
    which the car can move (start + `reset.countdown`); `wait_ready()` sleeps until then.
    """

    def __init__(self, profile: GameProfile | str | Path, *, track: str | None = None,
                 vars: dict[str, Any] | None = None, home: str | Path | None = None,
                 display: str | None = None) -> None:
        self.profile = profile if isinstance(profile, GameProfile) else load_profile(profile)
        if self.profile.launch is None or self.profile.launch.builtin:
            raise LaunchError(f"game {self.profile.name!r} has no launch command in its "
                              f"profile, so it cannot be launched")
        self.launch: LaunchConfig = self.profile.launch
        check_installed(self.launch, self.profile.name)
        self.values = {k: str(v) for k, v in self.launch.vars.items()}
        self.values.update({k: str(v) for k, v in (vars or {}).items()})
        self.track = self.category = None
        if self.launch.tracks is not None:
            self.track, self.category = resolve_track(self.launch.tracks, track,
                                                      self.profile.name)
            self.values.update(track=self.track, category=self.category)
        elif track is not None:
            raise LaunchError(f"game {self.profile.name!r} lists no tracks (launch.tracks), "
                              f"so a track cannot be chosen")
        self._home_arg = Path(home) if home is not None else None
        self._display_arg = display
        self.home: Path | None = None
        self.display: str | None = None
        self.process: subprocess.Popen | None = None
        self.window: Any = None
        self.ready_at = 0.0
        self._vdisplay: Any = None
        self._tmp_home: str | None = None
        self._keys: Any = None
        self._previous_sigterm: Any = None
        self._stopped = True
        self.log_path: Path | None = None

    @property
    def countdown(self) -> float:
        """Seconds from a (re)start's last key until the car can move."""
        return self.profile.reset.countdown

    # -- start ---------------------------------------------------------------------------------
    def start(self) -> GameLauncher:
        if not self._stopped:
            raise LaunchError(f"{self.profile.name} is already running")
        self._stopped = False
        self._install_hooks()
        try:
            self._start()
        except BaseException:
            self.stop()
            raise
        return self

    def _start(self) -> None:
        launch = self.launch
        if launch.home == "private":
            if self._home_arg is None:
                self._tmp_home = tempfile.mkdtemp(prefix=f"pixeldrive-{self.profile.name}-")
                self.home = Path(self._tmp_home)
            else:
                self.home = self._home_arg
                self.home.mkdir(parents=True, exist_ok=True)
        else:
            self.home = Path.home()
        self.values["home"] = str(self.home)
        env = {**os.environ, "HOME": str(self.home)}
        env.update({k: fill(v, self.values) for k, v in launch.env.items()})
        prepare_home(launch, self.home, self.values, env)
        if self._display_arg is None:
            from pixeldrive.capture import VirtualDisplay

            w, h = (int(v) for v in launch.display_size.split("x"))
            self._vdisplay = VirtualDisplay(size=(w, h)).start()
            self.display = self._vdisplay.name
        else:
            self.display = self._display_arg
        env["DISPLAY"] = self.display
        assert launch.command is not None
        argv = [fill(a, self.values) for a in launch.command]
        # A file, not a pipe: nobody reads a pipe while the game runs, and a full one blocks it.
        self.log_path = self.home / ".pixeldrive-game.log"
        with open(self.log_path, "wb") as log:
            try:
                self.process = subprocess.Popen(
                    argv, env=env, cwd=fill(launch.cwd, self.values) if launch.cwd else None,
                    stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                    start_new_session=True, preexec_fn=_die_with_parent)
            except OSError as exc:
                raise LaunchError(f"cannot start {argv[0]}: {exc}") from None
        from ..window import wait_for_window

        assert self.profile.window is not None
        try:
            self.window = wait_for_window(self.profile.window, self.display, launch.timeout,
                                          self.profile.match, self.process)
        except RuntimeError as exc:  # the game exited first
            tail = self.log_path.read_text(errors="replace").strip()[-1500:]
            raise LaunchError(f"{exc}; its output ends:\n{tail}") from None
        self._enter_window()
        self._press(launch.start_keys)
        self.ready_at = time.monotonic() + self.countdown

    def _key_tapper(self) -> Any:
        if self._keys is None:
            from pixeldrive.actuation.xtest import XTestKeys

            self._keys = XTestKeys(self.display, backend="the game launcher")
        return self._keys

    def _enter_window(self) -> None:
        """Without a window manager the keyboard focus follows the pointer: put it inside."""
        tapper = self._key_tapper()
        if self.launch.pointer:
            r = self.window.region
            tapper.move_pointer(r.left + r.width // 2, r.top + r.height // 2)
        if self.profile.focus:
            tapper.focus(self.window.id)

    def _press(self, keys: list[KeyPress]) -> None:
        if keys:
            self._key_tapper().tap(keys)

    # -- while running -------------------------------------------------------------------------
    def restart(self) -> None:
        """Restart the race with the profile's reset keys; `ready_at` moves on."""
        self._check_running()
        self._enter_window()
        self._press(self.profile.reset.keys)
        time.sleep(self.profile.reset.settle)
        self.ready_at = time.monotonic() + self.countdown

    def wait_ready(self) -> None:
        """Sleep until the countdown after the last (re)start is over."""
        delay = self.ready_at - time.monotonic()
        if delay > 0:
            time.sleep(delay)

    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def _check_running(self) -> None:
        if not self.running():
            code = None if self.process is None else self.process.returncode
            raise LaunchError(f"{self.profile.name} is not running (exit status {code})")

    # -- stop ----------------------------------------------------------------------------------
    def stop(self) -> None:
        """Stop the game (its whole process group), its display and its temporary home; safe
        to call twice, from a signal handler or at exit."""
        if self._stopped:
            return
        self._stopped = True
        keys, self._keys = self._keys, None
        if keys is not None:
            with contextlib.suppress(Exception):
                keys.close()
        proc, self.process = self.process, None
        if proc is not None:
            _stop_group(proc)
        vdisplay, self._vdisplay = self._vdisplay, None
        if vdisplay is not None:
            vdisplay.stop()
        if self._tmp_home is not None:
            shutil.rmtree(self._tmp_home, ignore_errors=True)
            self._tmp_home = None
        self._remove_hooks()

    def _install_hooks(self) -> None:
        atexit.register(self.stop)
        if threading.current_thread() is threading.main_thread():
            self._previous_sigterm = signal.getsignal(signal.SIGTERM)
            signal.signal(signal.SIGTERM, self._on_sigterm)

    def _remove_hooks(self) -> None:
        atexit.unregister(self.stop)
        if (self._previous_sigterm is not None
                and threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGTERM) == self._on_sigterm):
            signal.signal(signal.SIGTERM, self._previous_sigterm)
        self._previous_sigterm = None

    def _on_sigterm(self, signum: int, frame: Any) -> None:
        previous = self._previous_sigterm
        self.stop()
        if callable(previous):
            previous(signum, frame)
        elif previous != signal.SIG_IGN:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)

    def __enter__(self) -> GameLauncher:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()

    def __repr__(self) -> str:
        where = f" on {self.track}" if self.track else ""
        state = f"running on {self.display}" if self.running() else "stopped"
        return f"GameLauncher({self.profile.name}{where}, {state})"


def _stop_group(proc: subprocess.Popen) -> None:
    """SIGTERM the process group, SIGKILL it if the leader has not exited in time."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=_STOP_TIMEOUT)
    except subprocess.TimeoutExpired:
        pass
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)  # stragglers of the group too
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=_STOP_TIMEOUT)
