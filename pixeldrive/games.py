"""Game profiles: how to see, drive and restart one game, from `configs/games/NAME.yaml`.

A profile names the window to capture (or a fixed screen region), an optional crop inside it,
the actuator and its key bindings or gamepad axes, the control rate, the key sequence that
restarts a race and the reward settings. Profiles are validated before anything opens; an error
names the file, the field and the reason (a `ConfigError`, like training configs).
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    field_validator,
    model_validator,
)

from pixeldrive.actuation import PROFILE_ACTUATORS
from pixeldrive.capture import MatchMode, Region, RegionError

from .line_teacher import LineTeacherConfig
from .reward.control_gauge import ControlGaugeConfig
from .road_follower import RoadFollowerConfig
from .speed_bar import SpeedBarConfig
from .validation import ConfigError, read_yaml, validate_model

GAMES_PACKAGE_DIR = "games"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _check_region_text(value: str | None) -> str | None:
    if value is None:
        return None
    try:
        if not value.strip().startswith("monitor:"):
            Region.parse(value)
    except RegionError as exc:
        raise ValueError(str(exc)) from None
    return value


def _check_rect_text(value: str) -> str:
    """An "x,y,w,h" rectangle of a picture (a screen's `monitor:N` has no place inside one)."""
    if value.strip().startswith("monitor:"):
        raise ValueError(f"expected 'x,y,w,h' in the picture's pixels, got {value!r}")
    _check_region_text(value)
    return value


class KeysConfig(_Strict):
    """X keysym names for the keyboard actuator (`xev` shows the name of any key)."""

    left: str = "Left"
    right: str = "Right"
    accel: str = "Up"
    brake: str = "Down"
    period: float = Field(0.1, gt=0.0, le=2.0)  # duty-cycle period for analog values (s)

    @model_validator(mode="after")
    def _distinct(self) -> KeysConfig:
        names = (self.left, self.right, self.accel, self.brake)
        if len(set(names)) != 4:
            raise ValueError("left: the four keys must be different keys")
        return self


class GamepadConfig(_Strict):
    """Virtual gamepad settings; which fields apply depends on the actuator."""

    name: str = "pixeldrive virtual gamepad"  # uinput: the device name games list
    device_id: int = Field(1, ge=1, le=16)  # vjoy: the vJoy device number
    steer_axis: str = "X"  # vjoy only: uinput and vgamepad have a fixed Xbox 360 layout
    accel_axis: str = "RZ"
    brake_axis: str = "Z"


class KeyPress(_Strict):
    key: str  # X keysym name, e.g. Escape, Return, F2, r
    hold: float = Field(0.05, ge=0.0, le=5.0)  # seconds the key stays down
    after: float = Field(0.3, ge=0.0, le=30.0)  # seconds to wait before the next key


class ResetConfig(_Strict):
    keys: list[KeyPress] = Field(default_factory=list)  # pressed in order at every reset
    settle: float = Field(0.5, ge=0.0, le=60.0)  # seconds to wait after the keys
    # Seconds after `settle` (and after a launch's start keys) before the car can move, e.g.
    # a start-light sequence: a stuck detector must not count them.
    countdown: float = Field(0.0, ge=0.0, le=60.0)


class RewardConfig(_Strict):
    source: Literal["constant", "estimator"] = "constant"
    value: float = 0.0  # constant: reward of every step
    stuck_steps: int = Field(50, ge=1)  # steps of an (almost) unchanging picture that end it
    stuck_threshold: float = Field(0.5, ge=0.0, le=255.0)  # mean gray change per pixel
    # where the HUD shows the speed: the episode also ends after `stuck_steps` steps read at or
    # under this many km/h (a car pinned against a wall still shows a moving picture: smoke,
    # mirror, dashboard); None: the picture alone decides
    stuck_speed: float | None = Field(None, ge=0.0)
    # and after `crawl_steps` steps read under `crawl_speed` km/h: a car lost on the grass or
    # in a run-off area crawls on without ever stopping; None: no such rule
    crawl_speed: float | None = Field(None, gt=0.0)
    crawl_steps: int = Field(150, ge=1)
    offroad_grace: int = Field(0, ge=0)  # estimator: steps off the road before it ends
    offroad_penalty: float = Field(20.0, ge=0.0)  # estimator: reward of that last step, negated
    options: dict[str, Any] = Field(default_factory=dict)  # RewardEstimator keyword arguments
    # off the tarmac from the ground's colour by the car (`pixeldrive.reward.SurfaceDetector`
    # arguments: patches, model, work_width, threshold); every reward source reports it
    surface: dict[str, Any] | None = None

    @field_validator("surface")
    @classmethod
    def _surface(cls, value: dict[str, Any] | None) -> dict[str, Any] | None:
        if value is not None:
            from .reward.surface import SurfaceDetector

            try:
                SurfaceDetector(**value)
            except TypeError as exc:
                raise ValueError(f"unknown or missing surface setting: {exc}") from None
        return value


_PLACEHOLDER = re.compile(r"{([^{}]*)}")
BUILTIN_PLACEHOLDERS = ("home",)  # the game's home folder
TRACK_PLACEHOLDERS = ("track", "category")  # with `tracks`: the chosen track, its folder's parent


class SetupStep(_Strict):
    """A command run in a fresh game home before the edits (e.g. the game's own first-start
    script that fills it); `{placeholders}` are filled in, HOME and `env` are set."""

    command: list[str] = Field(min_length=1)
    cwd: str | None = None


class ConfigEdit(_Strict):
    """One change to a game's config file in the XML params format (TORCS): set `attribute`
    in `section` ("A/B": nested sections, created when missing) to `value`, or with `remove`
    delete the attribute, or the whole section when no attribute is given."""

    file: str  # relative to the game home (or absolute); placeholders allowed
    section: str = Field(min_length=1)
    attribute: str | None = None
    value: str | None = None
    kind: Literal["str", "num"] = "str"  # attstr or attnum
    remove: bool = False

    @field_validator("value", mode="before")
    @classmethod
    def _text(cls, value: Any) -> Any:
        return value if value is None or isinstance(value, str) else str(value)

    @model_validator(mode="after")
    def _shape(self) -> ConfigEdit:
        if self.remove and self.value is not None:
            raise ValueError("value: an edit that removes takes no value")
        if not self.remove and (self.attribute is None or self.value is None):
            raise ValueError("value: set `attribute` and `value`, or `remove: true`")
        return self


class TracksConfig(_Strict):
    """Where the game's tracks are: every folder `glob` matches is a track named after it
    (`{track}`), its parent folder's name is `{category}`."""

    glob: str = Field(min_length=1)
    default: str = Field(min_length=1)


class LaunchConfig(_Strict):
    """How `--headless` starts the game on the virtual display."""

    builtin: bool = False  # run `pixeldrive window` with `args`
    command: list[str] | None = None  # or any other program, argv style; placeholders allowed
    args: list[str] = Field(default_factory=list)
    timeout: float = Field(20.0, gt=0.0, le=600.0)  # seconds for its window to appear
    cwd: str | None = None  # the command's working folder
    requires: list[str] = Field(default_factory=list)  # programs or files the game needs
    install_hint: str = ""  # how to install them, shown when one is missing
    home: Literal["inherit", "private"] = "inherit"  # private: HOME is a fresh folder
    env: dict[str, str] = Field(default_factory=dict)  # set for setup and the game
    setup: list[SetupStep] = Field(default_factory=list)  # run once in a fresh home
    edits: list[ConfigEdit] = Field(default_factory=list)  # applied before every start
    # applied after `edits` when the game's own driver is to drive (`record --controller
    # game`): e.g. a TORCS robot in the car instead of the human the keys steer
    game_driver_edits: list[ConfigEdit] = Field(default_factory=list)
    tracks: TracksConfig | None = None
    vars: dict[str, str | int | float] = Field(default_factory=dict)  # more placeholders
    display_size: str = "1024x768"  # the virtual display's size, WxH
    start_keys: list[KeyPress] = Field(default_factory=list)  # from its first window to a race
    pointer: bool = True  # move the pointer into the window (no window manager: focus)

    @field_validator("display_size")
    @classmethod
    def _size(cls, value: str) -> str:
        w, _, h = value.partition("x")
        if not (w.isdigit() and h.isdigit() and int(w) > 0 and int(h) > 0):
            raise ValueError(f"expected WIDTHxHEIGHT such as 1024x768, got {value!r}")
        return value

    @model_validator(mode="after")
    def _one(self) -> LaunchConfig:
        if self.builtin == bool(self.command):
            raise ValueError("builtin: set `builtin: true` or a `command`, exactly one")
        known = set(BUILTIN_PLACEHOLDERS) | set(self.vars)
        if self.tracks is not None:
            known |= set(TRACK_PLACEHOLDERS)
        texts = [("command", t) for t in self.command or []]
        texts += [(f"setup.{i}.command", t) for i, s in enumerate(self.setup) for t in s.command]
        texts += [(f"{name}.{i}", t) for name in ("edits", "game_driver_edits")
                  for i, e in enumerate(getattr(self, name))
                  for t in (e.file, e.section, e.value or "")]
        for where, text in texts:
            for name in _PLACEHOLDER.findall(text):
                if name not in known:
                    raise ValueError(f"{where}: unknown placeholder {{{name}}} in {text!r}; "
                                     f"known: {', '.join(sorted(known))} (add it to `vars`)")
        return self


class HudFieldConfig(_Strict):
    """A number the game prints on its HUD, read by `pixeldrive.reward.hud.HudReader`."""

    region: tuple[int, int, int, int]  # x, y, w, h in the window's pixels
    ink: tuple[int, int, int]  # the text's colour, R, G, B
    tolerance: int = Field(80, ge=0, le=255)  # max channel difference from `ink`
    pattern: str = r"(\d+)"  # regex over the text read; group 1 is the number
    glyphs: str  # glyph set (.npz) learned from labelled crops, relative to the games folder

    @field_validator("pattern")
    @classmethod
    def _regex(cls, value: str) -> str:
        try:
            if re.compile(value).groups < 1:
                raise ValueError(f"needs a group around the number, e.g. (\\d+), got {value!r}")
        except re.error as exc:
            raise ValueError(f"not a regular expression: {exc}") from None
        return value


class GameProfile(_Strict):
    name: str
    description: str = ""
    window: str | None = None  # window title to capture, matched per `match`
    match: MatchMode = "substring"
    region: str | None = None  # or a fixed screen region "x,y,w,h" / "monitor:N"
    crop: str | None = None  # "x,y,w,h" inside the window's client area (leave out a HUD)
    # "x,y,w,h" rectangles of the captured picture (the crop's pixels where there is one)
    # blanked (black) in the agent's observations: HUD parts that echo the agent's own
    # controls (a gauge of steer and pedals), which it would learn to copy instead of the road
    mask: list[Annotated[str, AfterValidator(_check_rect_text)]] = Field(default_factory=list)
    actuator: Literal[PROFILE_ACTUATORS] = "xtest"
    keys: KeysConfig = Field(default_factory=KeysConfig)
    gamepad: GamepadConfig = Field(default_factory=GamepadConfig)
    max_steer_rate: float | None = Field(8.0, gt=0.0)  # steer units per second; null: no limit
    control_hz: float = Field(10.0, gt=0.0, le=240.0)
    max_steps: int | None = Field(3000, ge=1)  # steps before an episode is truncated
    reset: ResetConfig = Field(default_factory=ResetConfig)
    reward: RewardConfig = Field(default_factory=RewardConfig)
    # XTest keys go to the window with the keyboard focus: give it to the game at every reset.
    focus: bool = True
    launch: LaunchConfig | None = None
    hud: dict[str, HudFieldConfig] = Field(default_factory=dict)  # e.g. speed, lap
    # the HUD's speed drawn as a bar into a box of the agent's frames (pixeldrive.speed_bar);
    # None: the agent sees the frames alone
    speed_bar: SpeedBarConfig | None = None
    # a scripted driver that follows the road in the picture (pixeldrive.road_follower), the
    # teacher for imitation on this game; None: the game has none
    road_follower: RoadFollowerConfig | None = None
    # how `dataset relabel` registers frames against the game's robot drives and labels them
    # (pixeldrive.line_teacher); None: the game has no reference driver to relabel with
    line_teacher: LineTeacherConfig | None = None
    # where the HUD draws the driver's controls (pixeldrive.reward.control_gauge): the stored
    # controls of `record --controller game`; None: the game draws none
    control_gauge: ControlGaugeConfig | None = None
    start_hint: str = ""  # how to start the game, shown when its window is missing

    _check_region = field_validator("region", "crop")(_check_region_text)

    @property
    def mask_rects(self) -> list[tuple[int, int, int, int]]:
        """`mask` as (x, y, w, h) tuples."""
        return [(r.left, r.top, r.width, r.height) for r in map(Region.parse, self.mask)]

    @model_validator(mode="after")
    def _target(self) -> GameProfile:
        if (self.window is None) == (self.region is None):
            raise ValueError("window: give a window title or a screen region, exactly one")
        if self.crop is not None and self.window is None:
            raise ValueError("crop: a crop applies inside a window; a region is already cropped")
        if self.crop is not None and self.crop.strip().startswith("monitor:"):
            raise ValueError("crop: must be 'x,y,w,h' inside the window's client area")
        if self.launch is not None and self.window is None:
            raise ValueError("launch: a launched game is found by its window title; set window")
        if self.speed_bar is not None and "speed" not in self.hud:
            raise ValueError("speed_bar: draws the HUD's speed, but hud has no speed field; "
                             "add hud.speed (docs/reward.md) or leave speed_bar out")
        pad = self.gamepad
        remapped = (pad.steer_axis, pad.accel_axis, pad.brake_axis) != ("X", "RZ", "Z")
        if remapped and self.actuator != "vjoy":
            raise ValueError(f"gamepad.steer_axis: only the vjoy actuator maps gamepad axes "
                             f"(uinput and vgamepad are fixed Xbox 360 pads); this profile "
                             f"uses {self.actuator}")
        return self

    @property
    def period(self) -> float:
        """Seconds per control step."""
        return 1.0 / self.control_hz

    def actuator_kwargs(self, name: str, display: str | None = None) -> dict[str, Any]:
        """Keyword arguments for `actuation.make_actuator(name, ...)` from this profile."""
        from pixeldrive.actuation import KeyBindings

        kw: dict[str, Any] = {"max_steer_rate": self.max_steer_rate}
        if name == "xtest":
            k = self.keys
            kw.update(display=display, period=k.period,
                      bindings=KeyBindings(k.left, k.right, k.accel, k.brake))
        elif name == "uinput":
            kw["name"] = self.gamepad.name
        elif name == "vjoy":
            pad = self.gamepad
            kw.update(device_id=pad.device_id, steer_axis=pad.steer_axis,
                      accel_axis=pad.accel_axis, brake_axis=pad.brake_axis)
        return kw


def validate_profile(data: Any, source: str = "<profile>") -> GameProfile:
    """A mapping → `GameProfile`, or `ConfigError` naming `source`, the field and the reason."""
    return validate_model(GameProfile, data, source,
                          "see configs/games/pixeldrive.yaml for every field")


def games_dir() -> Path:
    """The folder of the shipped profiles, in the checkout or the installed package."""
    return Path(str(resources.files("pixeldrive.configs").joinpath(GAMES_PACKAGE_DIR)))


def list_games() -> list[str]:
    """Names of the shipped profiles."""
    return sorted(p.stem for p in games_dir().glob("*.yaml"))


def _profile_path(name_or_path: str | Path) -> Path:
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml") and not path.is_file():
        path = games_dir() / f"{name_or_path}.yaml"
        if not path.exists():
            raise ConfigError(str(name_or_path), "(name)", "not a file and not a shipped game; "
                              f"games: {', '.join(list_games())}")
    elif not path.exists():
        raise ConfigError(str(path), "(file)", "no such file")
    return path


def _merged(base: Any, over: Any) -> Any:
    """`over` on top of `base`: mappings merge key by key, anything else replaces."""
    if isinstance(base, dict) and isinstance(over, dict):
        return {**base, **{k: _merged(base.get(k), v) for k, v in over.items()}}
    return over


def _profile_data(path: Path, seen: tuple[Path, ...] = ()) -> Any:
    """A profile file's mapping with its `extends: NAME` chain resolved (a variant of a game,
    e.g. another camera, states only what differs)."""
    data = read_yaml(path)
    if not isinstance(data, dict) or "extends" not in data:
        return data
    base_name = data.pop("extends")
    if not isinstance(base_name, str):
        raise ConfigError(str(path), "extends", "must name a shipped profile or a YAML file")
    base_path = _profile_path(base_name if not base_name.endswith((".yaml", ".yml"))
                              else path.parent / base_name)
    seen = (*seen, path.resolve())
    if base_path.resolve() in seen:
        raise ConfigError(str(path), "extends", f"{base_name!r} extends itself in the end")
    return _merged(_profile_data(base_path, seen), data)


def load_profile(name_or_path: str | Path) -> GameProfile:
    """A shipped profile by name (`pixeldrive`, `torcs`) or a YAML file by path."""
    path = _profile_path(name_or_path)
    return validate_profile(_profile_data(path), str(path))
