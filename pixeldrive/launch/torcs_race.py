"""TORCS robot drivers: a robot in the profile's car, graphical or in a text-mode race.

A TORCS race file (the profile's quick race, `config/raceman/quickrace.xml` in the game
home) lists its drivers in the `Drivers` section, and the profile's `launch.edits` put the
human driver there. `robot_in_car` returns the profile with edits appended that put a robot
(a driver module such as inferno, and its slot: car7-trb1 is inferno 9) there instead, for a
graphical race the camera follows. `robot_race` runs that race without graphics
(`torcs-bin -r RACE.xml`, about a thousand times real time) in a private home prepared from
the same profile, and reads TORCS's own results file: laps, total time, best lap, top speed,
damage.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from ..games import ConfigEdit, GameProfile
from .game import LaunchError, check_installed, fill, prepare_home, resolve_track
from .params import ParamEdit, ParamsFile, apply_edits

_RACE_TIMEOUT = 600.0
_CAMERAS = "Display Mode"  # graph.xml's section of the camera of each driver, by name
_DISTANCE = re.compile(r"Leader Distance:\s*([\d.]+)\s*\[km\]")


@dataclass(frozen=True)
class RobotResult:
    """One robot's race from TORCS's results file (times in s, speeds in km/h)."""

    track: str
    driver: str  # as TORCS names it, e.g. "inferno 9"
    car: str
    laps: int
    total_time: float
    best_lap: float
    top_speed_kmh: float
    mean_speed_kmh: float | None  # the distance TORCS reports over the total time
    damage: float
    wall_seconds: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _race_file(profile: GameProfile) -> str:
    """The race file the profile's edits put the drivers into."""
    launch = profile.launch
    for edit in launch.edits if launch is not None else []:
        if edit.section.split("/")[0] == "Drivers":
            return edit.file
    raise LaunchError(f"game {profile.name!r}: no launch edit sets a `Drivers` section, so "
                      f"there is no race file to put a robot driver into")


def robot_edits(race_file: str, module: str, idx: int) -> list[ConfigEdit]:
    """Edits that make `module` `idx` the race's one driver, and the one in focus."""
    return [
        ConfigEdit(file=race_file, section="Drivers", remove=True),
        ConfigEdit(file=race_file, section="Drivers", attribute="maximum number", value="40",
                   kind="num"),
        ConfigEdit(file=race_file, section="Drivers", attribute="focused module", value=module),
        ConfigEdit(file=race_file, section="Drivers", attribute="focused idx", value=str(idx),
                   kind="num"),
        ConfigEdit(file=race_file, section="Drivers/1", attribute="idx", value=str(idx),
                   kind="num"),
        ConfigEdit(file=race_file, section="Drivers/1", attribute="module", value=module),
    ]


def robot_in_car(profile: GameProfile, module: str = "inferno", idx: int = 9) -> GameProfile:
    """`profile` with robot `module` `idx` driving in place of the human (graphical race)."""
    launch = profile.launch
    if launch is None or launch.builtin:
        raise LaunchError(f"game {profile.name!r} has no launch command")
    edits = [*launch.edits, *robot_edits(_race_file(profile), module, idx)]
    # TORCS keeps the camera per driver name ("Player" for the human): the robot gets the
    # profile's camera too, or the view would be TORCS's default for a new name
    edits += [e.model_copy(update={"section": f"{_CAMERAS}/{module} {idx}"})
              for e in launch.edits if e.section == f"{_CAMERAS}/Player"]
    return profile.model_copy(update={"launch": launch.model_copy(update={"edits": edits})})


def robot_race(profile: GameProfile, track: str, module: str = "inferno", idx: int = 9,
               laps: int = 3, home: str | Path | None = None) -> RobotResult:
    """Race robot `module` `idx` alone for `laps` laps on `track` in text mode and return
    TORCS's results. `home`: the private game home to use (None: a temporary one)."""
    launch = profile.launch
    if launch is None or launch.builtin or not launch.command:
        raise LaunchError(f"game {profile.name!r} has no launch command")
    if laps < 1:
        raise ValueError(f"laps must be at least 1, got {laps}")
    check_installed(launch, profile.name)
    if launch.tracks is None:
        raise LaunchError(f"game {profile.name!r} lists no tracks (launch.tracks)")
    track, category = resolve_track(launch.tracks, track, profile.name)
    tmp = None if home is not None else tempfile.mkdtemp(prefix=f"pixeldrive-{profile.name}-")
    root = Path(home if home is not None else tmp)  # type: ignore[arg-type]
    try:
        root.mkdir(parents=True, exist_ok=True)
        values = {k: str(v) for k, v in launch.vars.items()}
        values.update(track=track, category=category, home=str(root), laps=str(laps))
        env = {**os.environ, "HOME": str(root)}
        env.update({k: fill(v, values) for k, v in launch.env.items()})
        prepare_home(launch, root, values, env)
        race_file = Path(fill(_race_file(profile), values))
        race_file = race_file if race_file.is_absolute() else root / race_file
        race = root / "pixeldrive-robot-race.xml"
        shutil.copyfile(race_file, race)
        apply_edits(race, [ParamEdit(e.section, e.attribute, e.value, e.kind, e.remove)
                           for e in robot_edits(str(race), module, idx)]
                    + [ParamEdit("Drivers", "maximum number", "1", "num")])
        results_dir = root / ".torcs" / "results" / race.stem
        shutil.rmtree(results_dir, ignore_errors=True)
        argv = [fill(a, values) for a in launch.command] + ["-r", str(race)]
        t0 = time.monotonic()
        try:
            done = subprocess.run(argv, cwd=fill(launch.cwd, values) if launch.cwd else None,
                                  env=env, capture_output=True, text=True,
                                  timeout=_RACE_TIMEOUT, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise LaunchError(f"the text-mode race on {track} ran past {_RACE_TIMEOUT:.0f} s"
                              ) from None
        wall = time.monotonic() - t0
        found = sorted(results_dir.glob("results-*.xml"))
        if done.returncode != 0 or not found:
            raise LaunchError(f"the text-mode race on {track} wrote no results (status "
                              f"{done.returncode}): {(done.stderr or done.stdout)[-1500:]}")
        distances = _DISTANCE.findall(done.stdout)
        return _read_results(found[-1], track, float(distances[-1]) if distances else None,
                             wall)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _read_results(path: Path, track: str, distance_km: float | None,
                  wall: float) -> RobotResult:
    """The first-ranked driver of a TORCS results file (`<track name>/Results/<race>/Rank/1`)."""
    params = ParamsFile(path)
    rank = None
    for sec in params.root.iter("section"):
        if sec.get("name") == "Rank":
            rank = next((c for c in sec.findall("section") if c.get("name") == "1"), None)
            break
    if rank is None:
        raise LaunchError(f"{path}: no ranked driver in TORCS's results")

    def val(name: str) -> str:
        for child in rank:
            if child.get("name") == name:
                return str(child.get("val"))
        raise LaunchError(f"{path}: the results have no {name!r}")

    total = float(val("time"))
    mean = None if distance_km is None or total <= 0 else round(distance_km * 3600 / total, 1)
    return RobotResult(track=track, driver=val("name"), car=val("car"), laps=int(val("laps")),
                       total_time=round(total, 3), best_lap=round(float(val("best lap time")), 3),
                       top_speed_kmh=round(float(val("top speed")) * 3.6, 1),
                       mean_speed_kmh=mean, damage=float(val("dammages")),
                       wall_seconds=round(wall, 2))
