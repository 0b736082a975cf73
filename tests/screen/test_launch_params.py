"""The params-file editor, the launch schema and the launcher's checks, without a game."""

from __future__ import annotations

from pathlib import Path

import pytest

from pixeldrive.config import ConfigError
from pixeldrive.games import load_profile, validate_profile
from pixeldrive.launch import GameLauncher, LaunchError, ParamEdit, ParamsFile, apply_edits
from pixeldrive.launch.game import prepare_home, resolve_track

SAMPLE = """<?xml version="1.0" encoding="UTF-8"?>
<!-- a comment before the root -->
<!DOCTYPE params SYSTEM "../params.dtd">
<params name="Quick Race" type="param" mode="mw">
  <section name="Tracks">
    <section name="1">
      <attstr name="name" val="forza"/>
      <!-- kept -->
    </section>
  </section>
  <section name="Drivers">
    <section name="1"><attstr name="module" val="berniw"/></section>
    <section name="2"><attstr name="module" val="tita"/></section>
  </section>
</params>
"""


def test_edits_set_create_and_remove_and_keep_the_prolog(tmp_path: Path) -> None:
    path = tmp_path / "quickrace.xml"
    path.write_text(SAMPLE)
    apply_edits(path, [
        ParamEdit("Tracks/1", "name", "g-track-1"),
        ParamEdit("Quick Race", "laps", "5", kind="num"),
        ParamEdit("Drivers", remove=True),
        ParamEdit("Drivers/1", "module", "human"),
    ])
    text = path.read_text()
    assert text.startswith('<?xml version="1.0" encoding="UTF-8"?>\n<!-- a comment before')
    assert '<!DOCTYPE params SYSTEM "../params.dtd">' in text and "<!-- kept -->" in text
    params = ParamsFile(path)
    assert params.get("Tracks/1", "name") == "g-track-1"
    assert params.get("Quick Race", "laps") == "5" and '<attnum name="laps" val="5"' in text
    assert params.get("Drivers/1", "module") == "human"
    assert not params.has_section("Drivers/2")
    params.apply(ParamEdit("Tracks/1", "name", remove=True))
    assert params.get("Tracks/1", "name") is None


def test_a_broken_file_is_named(tmp_path: Path) -> None:
    path = tmp_path / "bad.xml"
    path.write_text("<params><section name='x'></params>")
    with pytest.raises(ValueError, match="bad.xml: not valid XML"):
        ParamsFile(path)


MINIMAL = {"name": "g", "window": "G", "launch": {"command": ["g"]}}


@pytest.mark.parametrize(("launch", "field", "reason"), [
    ({"edits": [{"file": "a.xml", "section": "S", "value": "1"}]}, "launch.edits.0.value",
     "set `attribute` and `value`"),
    ({"edits": [{"file": "a.xml", "section": "S", "attribute": "a", "value": "{lpas}"}]},
     "launch.edits.0", "unknown placeholder {lpas}"),
    ({"command": ["g", "{track}"]}, "launch.command", "unknown placeholder {track}"),
    ({"home": "shared"}, "launch.home", "'inherit' or 'private'"),
    ({"display_size": "800"}, "launch.display_size", "WIDTHxHEIGHT"),
    ({"tracks": {"glob": "/x/*"}}, "launch.tracks.default", "Field required"),
    ({"setup": [{"command": []}]}, "launch.setup.0.command", "at least 1"),
])
def test_bad_launch_fields_are_named(launch: dict, field: str, reason: str) -> None:
    data = {**MINIMAL, "launch": {**MINIMAL["launch"], **launch}}
    with pytest.raises(ConfigError) as err:
        validate_profile(data, "g.yaml")
    assert err.value.field == field and reason in err.value.reason


@pytest.mark.parametrize(("extra", "field", "reason"), [
    ({"reset": {"countdown": -1}}, "reset.countdown", "greater than or equal to 0"),
    ({"hud": {"speed": {"region": [0, 0, 5], "ink": [0, 0, 255], "glyphs": "x.npz"}}},
     "hud.speed.region", ""),
    ({"hud": {"speed": {"region": [0, 0, 5, 5], "ink": [0, 0, 255], "glyphs": "x.npz",
                        "pattern": "\\d+"}}}, "hud.speed.pattern", "needs a group"),
])
def test_bad_countdown_and_hud_fields_are_named(extra: dict, field: str, reason: str) -> None:
    with pytest.raises(ConfigError) as err:
        validate_profile({"name": "g", "window": "G", **extra}, "g.yaml")
    assert err.value.field.startswith(field) and reason in err.value.reason


def test_torcs_profile_sets_up_a_private_quick_race() -> None:
    torcs = load_profile("torcs")
    launch = torcs.launch
    assert launch is not None and launch.home == "private" and launch.tracks is not None
    assert launch.tracks.default == "g-track-1"
    edits = {(e.section, e.attribute): e.value for e in launch.edits}
    assert edits[("Tracks/1", "name")] == "{track}"
    assert edits[("Preferences/Drivers/1", "auto reverse")] == "no"
    assert [k.key for k in launch.start_keys] == ["Return"] * 4
    assert set(torcs.hud) == {"speed", "lap"}


def test_tracks_are_validated_against_the_folders(tmp_path: Path) -> None:
    for cat, name in [("road", "g-track-1"), ("oval", "a-speedway")]:
        (tmp_path / cat / name).mkdir(parents=True)
    tracks = validate_profile({**MINIMAL, "launch": {**MINIMAL["launch"], "tracks": {
        "glob": f"{tmp_path}/*/*", "default": "g-track-1"}}}).launch.tracks
    assert resolve_track(tracks, None, "g") == ("g-track-1", "road")
    assert resolve_track(tracks, "a-speedway", "g") == ("a-speedway", "oval")
    with pytest.raises(LaunchError, match="no track 'forzza'; valid tracks: a-speedway, g-track-1"):
        resolve_track(tracks, "forzza", "g")


def test_a_missing_game_says_how_to_install_it() -> None:
    profile = validate_profile({**MINIMAL, "launch": {
        "command": ["nonexistent-game"], "requires": ["nonexistent-game-xyz"],
        "install_hint": "sudo apt-get install xyz"}})
    with pytest.raises(LaunchError, match=r"not installed .*install it: sudo apt-get install xyz"):
        GameLauncher(profile)


def test_setup_runs_once_then_edits_fill_placeholders(tmp_path: Path) -> None:
    profile = validate_profile({**MINIMAL, "launch": {
        "command": ["g"], "vars": {"laps": 3},
        "setup": [{"command": ["bash", "-c", f"echo run >> {tmp_path}/log; "
                               "mkdir -p cfg && cp $SRC cfg/race.xml"]}],
        "env": {"SRC": str(tmp_path / "src.xml")},
        "edits": [{"file": "cfg/race.xml", "section": "Quick Race", "attribute": "laps",
                   "value": "{laps}", "kind": "num"}]}})
    (tmp_path / "src.xml").write_text(SAMPLE)
    home = tmp_path / "home"
    home.mkdir()
    env = {"PATH": "/usr/bin:/bin", "HOME": str(home), "SRC": str(tmp_path / "src.xml")}
    for _ in range(2):
        prepare_home(profile.launch, home, {"home": str(home), "laps": "7"}, env)
    assert (tmp_path / "log").read_text() == "run\n"
    assert ParamsFile(home / "cfg" / "race.xml").get("Quick Race", "laps") == "7"
