import cv2
import numpy as np
import pytest
from reward_frames import project_canvas, road_canvas

from pixeldrive.reward import RewardEstimator, SpeedometerReader

REGION = (0.6, 0.8, 0.98, 0.98)


def hud_frame(value: int, size=(128, 128), font=cv2.FONT_HERSHEY_SIMPLEX, light=True,
              seed=0) -> np.ndarray:
    w, h = size
    rng = np.random.default_rng(seed)
    f = rng.integers(60, 140, (h, w)).astype(np.uint8)
    x0, y0, x1, y1 = (int(REGION[0] * w), int(REGION[1] * h), int(REGION[2] * w),
                      int(REGION[3] * h))
    cv2.rectangle(f, (x0, y0), (x1, y1), 20 if light else 235, -1)
    height = int(0.7 * (y1 - y0))
    scale = cv2.getFontScaleFromHeight(font, height, 2)
    cv2.putText(f, str(value), (x0 + 3, y1 - int(0.15 * (y1 - y0))), font, scale,
                230 if light else 25, max(1, height // 10), cv2.LINE_AA)
    return f


@pytest.fixture(scope="module")
def reader():
    return SpeedometerReader(region=REGION)


@pytest.mark.parametrize("value", [0, 7, 42, 105, 188, 219, 306])
@pytest.mark.parametrize("size,font", [
    ((128, 128), cv2.FONT_HERSHEY_SIMPLEX), ((480, 360), cv2.FONT_HERSHEY_DUPLEX),
    ((320, 240), cv2.FONT_HERSHEY_PLAIN),
])
def test_reads_rendered_digits(reader, value, size, font):
    assert reader.read_value(hud_frame(value, size, font)) == value


def test_dark_digits_and_brightness_do_not_matter(reader):
    f = hud_frame(163, (320, 240), light=False)
    assert reader.read_value(f) == 163
    dim = (f.astype(np.float32) * 0.5 + 10).astype(np.uint8)
    assert reader.read_value(dim) == 163
    assert SpeedometerReader(REGION, light_digits=False).read_value(f) == 163
    rgb = np.repeat(f[..., None], 3, axis=2)
    assert reader.read(rgb) == pytest.approx(163 / 3.6)


@pytest.mark.parametrize("kind", ["flat", "noise", "road"])
def test_no_digits_reads_none(reader, kind):
    rng = np.random.default_rng(1)
    if kind == "flat":
        f = np.full((128, 128), 90, np.uint8)
    elif kind == "noise":
        f = rng.integers(0, 256, (128, 128)).astype(np.uint8)
    else:
        f = project_canvas(road_canvas(0.2, 0.1))
    assert reader.read_value(f) is None


def test_estimator_takes_the_read_out_and_masks_it():
    est = RewardEstimator(speedometer=SpeedometerReader(REGION, to_m_s=1 / 3.6))
    assert REGION in est.mask.rects
    frame = project_canvas(road_canvas(0.3, 0.05))
    x0, y0, x1, y1 = 77, 102, 125, 125
    cv2.rectangle(frame, (x0, y0), (x1, y1), 20, -1)
    cv2.putText(frame, "90", (x0 + 3, y1 - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.6, 230, 2,
                cv2.LINE_AA)
    e = est.update(frame)
    assert e.speed_from == "speedometer" and e.speed == pytest.approx(25.0)
    assert e.track_pos == pytest.approx(0.3, abs=0.05)
    assert not e.stuck


def test_region_is_checked():
    with pytest.raises(ValueError, match="region"):
        SpeedometerReader(region=(0.5, 0.5, 0.4, 0.9))
