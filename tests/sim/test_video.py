"""Videos: the codec picked (H.264 where OpenCV has it, else mp4v), quietly; the drive's HUD."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from pixeldrive import video
from pixeldrive.controllers import sim_controller
from pixeldrive.envs.race import RaceEnv
from pixeldrive.episodes import run_episode


def written_fourcc(path: Path) -> str:
    cap = cv2.VideoCapture(str(path))
    code = int(cap.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode().lower()
    cap.release()
    return code


def write_frames(path: Path, n: int = 5) -> video.VideoWriter:
    writer = video.VideoWriter(path, 10, (64, 48))
    for k in range(n):
        writer.write(np.full((48, 64, 3), 20 * k, np.uint8))
    writer.close()
    return writer


def test_the_codec_is_h264_where_opencv_has_it_else_mp4v(tmp_path: Path) -> None:
    writer = write_frames(tmp_path / "a.mp4")
    if video.h264_fourcc() is None:
        assert writer.fourcc == "mp4v" and written_fourcc(tmp_path / "a.mp4") == "fmp4"
    else:
        assert writer.fourcc in video.H264_FOURCCS
        assert written_fourcc(tmp_path / "a.mp4") in ("avc1", "h264")


def test_without_h264_it_falls_back_to_mp4v(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(video, "h264_fourcc", lambda: None)
    writer = write_frames(tmp_path / "b.mp4")
    assert writer.fourcc == "mp4v" and writer.frames == 5
    assert written_fourcc(tmp_path / "b.mp4") == "fmp4"


def test_the_probe_for_h264_prints_nothing(capfd) -> None:
    video.h264_fourcc.cache_clear()
    video.h264_fourcc()
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_the_hud_reads_the_info_by_hand() -> None:
    hud = video.DriveHud(lambda frame: None)
    hud.on_reset(None, {"speed": 10.0, "lap": 0, "laps_done": 0.25, "steps": 7})
    assert [line.split() for line in hud.lines()] == [["36", "km/h"], ["lap", "1", "0.25"],
                                                      ["step", "7"]]


def test_play_frames_carry_the_hud_of_the_state_they_show() -> None:
    env = RaceEnv(track_seed="oval", render_mode="rgb_array", max_steps=4)
    raw, drawn = [], []
    hud = video.DriveHud(drawn.append)

    def frame(rgb: np.ndarray) -> None:
        raw.append(rgb.copy())
        hud.on_frame(rgb)

    run_episode(env, sim_controller("expert", env), seed=0, on_reset=hud.on_reset,
                on_step=hud.on_step, on_frame=frame)
    env.close()
    assert len(drawn) == 4
    for r, d in zip(raw, drawn, strict=True):
        h, w = r.shape[:2]
        assert not np.array_equal(d[: h // 6, : w // 3], r[: h // 6, : w // 3])  # the HUD box
        assert np.array_equal(d[h // 2:, w // 2:], r[h // 2:, w // 2:])  # the rest untouched
    # the text differs as the step count does
    assert not np.array_equal(drawn[0][: h // 6, : w // 3], drawn[3][: h // 6, : w // 3])
