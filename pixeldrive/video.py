"""Videos of episodes: what the cameras showed, as mp4, optionally with a HUD of the drive.

The codec is H.264 (`avc1`, what every browser plays): through PyAV's libx264 where PyAV is
installed (`pip install 'pixeldrive[video]'`), else through OpenCV where its build has an
H.264 encoder, else MPEG-4 part 2 (`mp4v`: VLC and ffmpeg play it, browsers do not) with a
one-line note saying how to get H.264. The opencv-python-headless wheels ship no H.264
encoder (its licence), so without PyAV it is mp4v there; OpenCV built against a system ffmpeg
with libx264 or openh264 gives H.264. (The wheels' VP9
encoder, which browsers play too, encodes about a hundred times slower than mp4v: no choice
for a video written while driving.)
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from fractions import Fraction
from functools import lru_cache
from pathlib import Path
from typing import Any

import cv2
import numpy as np

H264_FOURCCS = ("avc1", "H264")
FALLBACK_FOURCC = "mp4v"


@contextmanager
def _quiet_stderr() -> Iterator[None]:
    """ffmpeg reports each encoder it cannot open straight to file descriptor 2: a probe
    for one that is missing should not print a page of errors."""
    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    level = cv2.utils.logging.getLogLevel()
    try:
        os.dup2(devnull, 2)
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
        yield
    finally:
        cv2.utils.logging.setLogLevel(level)
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


@lru_cache(maxsize=1)
def h264_fourcc() -> str | None:
    """The fourcc that opens an H.264 encoder in this OpenCV build, or None (probed once)."""
    with tempfile.TemporaryDirectory() as folder, _quiet_stderr():
        for fourcc in H264_FOURCCS:
            probe = cv2.VideoWriter(os.path.join(folder, "probe.mp4"),
                                    cv2.VideoWriter_fourcc(*fourcc), 10, (64, 64))
            opened = probe.isOpened()
            probe.release()
            if opened:
                return fourcc
    return None


@lru_cache(maxsize=1)
def pyav_h264() -> bool:
    """Whether PyAV is installed with a libx264 encoder (its wheels have one; probed once)."""
    try:
        import av
    except ImportError:
        return False
    try:
        av.Codec("libx264", "w")
    except Exception:  # noqa: BLE001  (a PyAV built without it raises its own codec error)
        return False
    return True


_noted_fallback: list[bool] = []


def note_fallback(fourcc: str) -> None:
    """Say once per process that the video is not H.264, and how to get it."""
    if not _noted_fallback:
        _noted_fallback.append(True)
        print(f"video: writing {fourcc} (MPEG-4 part 2, browsers do not play it); "
              "pip install 'pixeldrive[video]' for H.264", file=sys.stderr)


class VideoWriter:
    """An mp4 written to a temporary name and renamed on close, so no half file remains.
    `fourcc` is the codec it writes and `backend` what writes it: H.264 through PyAV
    (`pyav`), else OpenCV's H.264 or mp4v (`opencv`; module docstring)."""

    def __init__(self, path: str | os.PathLike, fps: float, size: tuple[int, int]) -> None:
        self.path = Path(path)
        if self.path.parent and not self.path.parent.exists():
            raise FileNotFoundError(f"video folder {self.path.parent} does not exist")
        self._tmp = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix or '.mp4'}")
        self.frames = 0
        if pyav_h264():
            self._open_pyav(fps, size)
            return
        self.backend, self.fourcc = "opencv", h264_fourcc() or FALLBACK_FOURCC
        if self.fourcc == FALLBACK_FOURCC:
            note_fallback(self.fourcc)
        self._writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*self.fourcc),
                                       fps, size)
        if not self._writer.isOpened():
            raise RuntimeError(f"cannot open a video writer for {self.path} (codec {self.fourcc})")

    def _open_pyav(self, fps: float, size: tuple[int, int]) -> None:
        import av

        self.backend, self.fourcc = "pyav", "avc1"
        self._container = av.open(str(self._tmp), mode="w", format="mp4")
        self._stream = self._container.add_stream(
            "libx264", rate=Fraction(fps).limit_denominator(1001),
            options={"crf": "20", "preset": "veryfast"})
        # yuv420p (what browsers decode) halves the chroma: its sides must be even, so an odd
        # frame loses its last column or row
        self._even = (size[0] - size[0] % 2, size[1] - size[1] % 2)
        self._stream.width, self._stream.height = self._even
        self._stream.pix_fmt = "yuv420p"

    def write(self, rgb: np.ndarray) -> None:
        if self.backend == "pyav":
            import av

            w, h = self._even
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb[:h, :w]),
                                               format="rgb24")
            for packet in self._stream.encode(frame):
                self._container.mux(packet)
        else:
            self._writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        if self.backend == "pyav":
            if self.frames:
                for packet in self._stream.encode():  # flush the encoder's delayed frames
                    self._container.mux(packet)
            self._container.close()
        else:
            self._writer.release()
        if keep and self.frames:
            os.replace(self._tmp, self.path)
        elif self._tmp.exists():
            self._tmp.unlink()


class DriveHud:
    """Speed, lap and step drawn in a corner of each video frame, from the env's info.

    Hand it to `run_episode`: `on_reset` and `on_step` keep the newest info, `on_frame` draws
    it onto the frame `env.render()` gave before the next step (the state that frame shows).
    """

    def __init__(self, write) -> None:
        self._write = write
        self._info: Mapping[str, Any] = {}

    def on_reset(self, obs: Any, info: Mapping[str, Any]) -> None:
        self._info = info

    def on_step(self, step: Any, stats: Any) -> None:
        self._info = step.info

    def lines(self) -> list[str]:
        i = self._info
        return [f"{float(i.get('speed', 0.0)) * 3.6:5.0f} km/h",
                f"lap {int(i.get('lap', 0)) + 1}  {float(i.get('laps_done', 0.0)):.2f}",
                f"step {int(i.get('steps', 0))}"]

    def on_frame(self, rgb: np.ndarray) -> None:
        self._write(draw_hud(rgb, self.lines()))


def draw_hud(rgb: np.ndarray, lines: list[str]) -> np.ndarray:
    """A copy of `rgb` with `lines` in white on a dark box in the top-left corner."""
    out = np.ascontiguousarray(rgb).copy()
    scale = max(0.35, out.shape[0] / 720)
    thickness = 1 if scale < 0.8 else 2
    height = int(22 * scale) + 4
    width = max(cv2.getTextSize(t, cv2.FONT_HERSHEY_SIMPLEX, scale, thickness)[0][0]
                for t in lines) + 10
    box = out[:height * len(lines) + 6, :width]
    box[:] = (box * 0.35).astype(np.uint8)  # darkened, so the text reads on sky or grass
    for k, text in enumerate(lines):
        cv2.putText(out, text, (5, height * (k + 1)), cv2.FONT_HERSHEY_SIMPLEX, scale,
                    (255, 255, 255), thickness, cv2.LINE_AA)
    return out
