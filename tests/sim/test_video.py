"""Videos: H.264 through PyAV, else OpenCV's H.264 or mp4v with a note; the drive's HUD."""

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


def test_pyav_writes_h264_that_reopens_with_every_frame(tmp_path: Path) -> None:
    import av  # the dev extra installs it, as the video extra does

    frames = [np.zeros((48, 64, 3), np.uint8) for _ in range(12)]
    for k, f in enumerate(frames):
        f[:, :, 0] = 20 * k  # red ramps up: a BGR/RGB mix-up would show as blue
        f[10:20, 5 * k: 5 * k + 8] = 255  # a white block moving right
    writer = video.VideoWriter(tmp_path / "h.mp4", 10, (64, 48))
    for f in frames:
        writer.write(f)
    writer.close()
    assert writer.backend == "pyav" and writer.fourcc == "avc1"
    with av.open(str(tmp_path / "h.mp4")) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264"
        assert (stream.width, stream.height) == (64, 48)
        decoded = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
    assert len(decoded) == len(frames)
    for got, sent in zip(decoded, frames, strict=True):
        assert np.abs(got.astype(int) - sent).mean() < 6
    assert not list(tmp_path.glob(".*partial*"))  # renamed into place


def test_an_odd_sized_video_loses_a_column_not_the_file(tmp_path: Path) -> None:
    writer = video.VideoWriter(tmp_path / "odd.mp4", 10, (65, 49))
    writer.write(np.zeros((49, 65, 3), np.uint8))
    writer.close()
    cap = cv2.VideoCapture(str(tmp_path / "odd.mp4"))
    assert (cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (64, 48)
    cap.release()


def test_without_pyav_the_codec_is_h264_where_opencv_has_it_else_mp4v(
        tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(video, "pyav_h264", lambda: False)
    writer = write_frames(tmp_path / "a.mp4")
    assert writer.backend == "opencv"
    if video.h264_fourcc() is None:
        assert writer.fourcc == "mp4v" and written_fourcc(tmp_path / "a.mp4") == "fmp4"
    else:
        assert writer.fourcc in video.H264_FOURCCS
        assert written_fourcc(tmp_path / "a.mp4") in ("avc1", "h264")


def test_without_h264_it_falls_back_to_mp4v_with_a_note(tmp_path: Path, monkeypatch,
                                                        capfd) -> None:
    monkeypatch.setattr(video, "pyav_h264", lambda: False)
    monkeypatch.setattr(video, "h264_fourcc", lambda: None)
    monkeypatch.setattr(video, "_noted_fallback", [])
    capfd.readouterr()
    writer = write_frames(tmp_path / "b.mp4")
    write_frames(tmp_path / "c.mp4")
    assert writer.fourcc == "mp4v" and writer.frames == 5
    assert written_fourcc(tmp_path / "b.mp4") == "fmp4"
    note = capfd.readouterr().err.strip().splitlines()
    assert note == ["video: writing mp4v (MPEG-4 part 2, browsers do not play it); "
                    "pip install 'pixeldrive[video]' for H.264"]  # once, not per video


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
