"""TORCS robot drivers from the profile: the race edits and TORCS's results file."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from pixeldrive.games import load_profile
from pixeldrive.launch import LaunchError
from pixeldrive.launch.torcs_race import _read_results, robot_in_car, robot_race

RESULTS = """<?xml version="1.0" encoding="UTF-8"?>
<params name="Results">
  <section name="CG Speedway number 1">
    <section name="Results"><section name="Quick Race">
      <attnum name="laps" val="3"/>
      <section name="Rank"><section name="1">
        <attstr name="name" val="inferno 9"/><attstr name="car" val="car7-trb1"/>
        <attnum name="laps" val="3"/><attnum name="time" val="125.484"/>
        <attnum name="best lap time" val="40.644"/><attnum name="top speed" val="68.6735"/>
        <attnum name="dammages" val="12"/>
      </section></section>
    </section></section>
  </section>
</params>
"""


def test_results_are_read_in_seconds_and_km_per_hour(tmp_path: Path) -> None:
    path = tmp_path / "results-1.xml"
    path.write_text(RESULTS)
    r = _read_results(path, "g-track-1", distance_km=6.173, wall=0.4)
    assert (r.driver, r.car, r.laps, r.best_lap, r.damage) == ("inferno 9", "car7-trb1", 3,
                                                                40.644, 12.0)
    assert r.top_speed_kmh == round(68.6735 * 3.6, 1)  # TORCS writes m/s
    assert r.mean_speed_kmh == round(6.173 * 3600 / 125.484, 1)


def test_results_without_a_ranked_driver_say_so(tmp_path: Path) -> None:
    path = tmp_path / "results-1.xml"
    path.write_text('<params name="Results"><section name="Header"/></params>')
    with pytest.raises(LaunchError, match="no ranked driver"):
        _read_results(path, "g-track-1", None, 0.0)


def test_robot_in_car_replaces_the_human_and_gives_it_the_profiles_camera() -> None:
    profile = robot_in_car(load_profile("torcs"), "inferno", 9)
    edits = profile.launch.edits
    last = {(e.section, e.attribute): e.value for e in edits}  # later edits win
    assert last[("Drivers/1", "module")] == "inferno"
    assert last[("Drivers/1", "idx")] == "9"
    assert last[("Drivers", "focused module")] == "inferno"
    assert last[("Display Mode/inferno 9", "camera")] == last[("Display Mode/Player", "camera")]
    assert last[("Display Mode/inferno 9", "camera")] == "{camera}"  # the profile's variable
    assert load_profile("torcs").launch.edits != edits  # the shipped profile is untouched


needs_torcs = pytest.mark.skipif(not Path("/usr/lib/x86_64-linux-gnu/torcs/torcs-bin").exists(),
                                 reason="TORCS not installed (sudo apt-get install torcs)")


@needs_torcs
def test_a_text_mode_robot_race_gives_torcs_own_lap_time(tmp_path: Path) -> None:
    r = robot_race(load_profile("torcs"), "g-track-1", "inferno", 9, laps=1, home=tmp_path)
    assert (r.laps, r.car, r.driver) == (1, "car7-trb1", "inferno 9")
    # a standing-start lap of the 2,058 m g-track-1 at racing speed
    assert 38.0 < r.best_lap < 50.0 and 150 < r.top_speed_kmh < 320
    assert r.wall_seconds < 60  # text mode, far faster than real time
    shutil.rmtree(tmp_path, ignore_errors=True)


@needs_torcs
def test_an_unknown_track_is_refused_with_the_valid_names() -> None:
    with pytest.raises(LaunchError, match="valid tracks"):
        robot_race(load_profile("torcs"), "no-such-track")
