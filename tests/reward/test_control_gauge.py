"""`ControlGauge`: the driver's controls read off bars the HUD draws (TORCS's G graph)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from pixeldrive.games import load_profile
from pixeldrive.reward.control_gauge import ControlGauge, ControlGaugeConfig

BLUE, WHITE, RED = (0, 0, 255), (255, 255, 255), (255, 0, 0)
DATA = Path(__file__).parents[1] / "data" / "torcs_gauge"


def gauge_frame(left: int = 0, right: int = 0, up: int = 0, down: int = 0) -> np.ndarray:
    """A gray 120x100 frame with a G graph from the pixel corner (50, 40) drawn as TORCS
    draws it: a white cross, blue bars 4 px thick over it (steer along rows 38-41, pedals along
    columns 48-51), a red line from the origin over them."""
    f = np.full((100, 120, 3), 90, np.uint8)
    f[40, 20:81] = WHITE
    f[10:71, 50] = WHITE
    f[38:42, 48:52] = BLUE  # where the bars overlap
    f[38:42, 50 - left:50 + right] = BLUE
    f[40 - up:40, 48:52] = BLUE
    f[40:40 + down, 48:52] = BLUE
    f[40, 35:51] = RED  # the acceleration vector, drawn last
    return f


CONFIG = ControlGaugeConfig(origin=(50, 40), steer_px=40, pedal_px=20, ink=BLUE)


@pytest.mark.parametrize(("bars", "controls"), [
    ({}, [0.0, 0.0, 0.0]),
    ({"left": 20, "up": 10}, [-0.5, 0.5, 0.0]),      # TORCS: a bar to the left is a left turn
    ({"right": 30, "down": 20}, [0.75, 0.0, 1.0]),
    ({"right": 40, "up": 20}, [1.0, 1.0, 0.0]),
    ({"left": 2}, [0.0, 0.0, 0.0]),                  # inside the dead zone where bars overlap
])
def test_bar_lengths_are_the_controls(bars: dict, controls: list) -> None:
    np.testing.assert_allclose(ControlGauge(CONFIG).read(gauge_frame(**bars)), controls)


def test_steer_right_minus_one_flips_the_sign() -> None:
    flipped = CONFIG.model_copy(update={"steer_right": -1})
    np.testing.assert_allclose(ControlGauge(flipped).read(gauge_frame(left=20)), [0.5, 0, 0])


def test_an_origin_outside_the_frame_is_an_error_naming_the_field() -> None:
    far = CONFIG.model_copy(update={"origin": (500, 40)})
    with pytest.raises(ValueError, match="control_gauge.origin"):
        ControlGauge(far).read(gauge_frame())


def test_torcs_g_graph_frames_read_as_labelled_by_eye() -> None:
    """Crops of TORCS's G graph (inferno driving, 640x480) at (468, 340), each labelled with
    its bars' lengths counted in pixels on the crop."""
    labels = [line.split() for line in (DATA / "labels.txt").read_text().splitlines()
              if line and not line.startswith("#")]
    assert len(labels) >= 4
    gauge = ControlGauge(load_profile("torcs").control_gauge)
    for name, *values in labels:
        crop = cv2.cvtColor(cv2.imread(str(DATA / name)), cv2.COLOR_BGR2RGB)
        frame = np.zeros((480, 640, 3), np.uint8)
        frame[340:340 + crop.shape[0], 468:468 + crop.shape[1]] = crop
        np.testing.assert_allclose(gauge.read(frame), [float(v) for v in values], atol=1e-6,
                                   err_msg=name)
