import json

import cv2
import pytest

from pixeldrive.cli import main


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for command in ("sim", "train", "eval", "play", "report"):
        assert command in out


@pytest.mark.parametrize("command", ["train", "eval", "play", "sim", "record", "export"])
def test_help_gives_each_default_once_and_never_none(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = " ".join(capsys.readouterr().out.split())  # undo the wrapping
    assert "(default: None)" not in out and "(default: False)" not in out
    for line in out.split(" --"):  # one option's help at a time
        assert line.count("default") <= 2, line  # "default when ..., default otherwise"
    if command == "train":
        assert "default: d3qn" in out and "(default: the config's total_steps" in out
    if command == "play":
        assert out.count("(default: 1000)") == 1


def test_sim_expert_writes_a_video_and_reports_the_lap(tmp_path, capsys):
    video = tmp_path / "out.mp4"
    assert main(["sim", "--controller", "expert", "--episodes", "1", "--track-seed", "oval",
                 "--video", str(video), "--json"]) == 0
    row = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert row["termination"] == "laps" and row["lap_time"] > 20
    cap = cv2.VideoCapture(str(video))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, frame = cap.read()
    assert ok and frame.shape == (360, 480, 3)
    assert abs(frames - row["steps"]) <= 1
    assert not list(tmp_path.glob(".*partial*"))  # the temporary file was renamed away


def test_sim_errors_are_one_clear_line(tmp_path, capsys):
    assert main(["sim", "--episodes", "0"]) == 2
    assert "--episodes must be at least 1" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:  # refused while parsing, naming the option
        main(["sim", "--track-seed", "moon"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--track-seed" in err and "'moon' is not a track seed" in err and "oval" in err
    assert main(["sim", "--video", str(tmp_path / "missing" / "x.mp4")]) == 2
    assert "does not exist" in capsys.readouterr().err
