import math

import cv2
import numpy as np
import pytest
from reward_frames import ground_canvas, project_canvas

from pixeldrive.reward import PixelChangeSpeed, SpeedCalibration, ViewMask, fit_linear
from pixeldrive.sim import RaceSim


@pytest.fixture(scope="module")
def canvas():
    return ground_canvas(11)


def pair_speed(est: PixelChangeSpeed, a: np.ndarray, b: np.ndarray):
    est.reset()
    first = est.update(a)
    assert first.speed == 0.0 and first.raw == 0.0  # nothing to compare with yet
    return est.update(b)


def test_static_pair_gives_zero_speed(canvas):
    f = project_canvas(canvas)
    e = pair_speed(PixelChangeSpeed(), f, f.copy())
    assert e.from_flow and e.tracked >= 10
    assert e.speed < 0.02 and e.raw < 0.002 and e.change == 0.0


def test_brightness_and_contrast_change_is_not_motion(canvas):
    f = project_canvas(canvas)
    g = np.clip(f.astype(np.float32) * 0.6 + 45, 0, 255).astype(np.uint8)
    e = pair_speed(PixelChangeSpeed(), f, g)
    assert e.from_flow and e.speed < 0.1


@pytest.mark.parametrize("yaw", [0.0, 0.04])
def test_shifted_texture_speed_rises_with_the_shift(canvas, yaw):
    est = PixelChangeSpeed(calibration=None)
    a = project_canvas(canvas)
    speeds = []
    for d in (0.05, 0.2, 0.5, 1.0, 1.6):
        # the car moves d metres forward (and turns) between the frames
        b = project_canvas(canvas, pose=(d * math.cos(yaw / 2), d * math.sin(yaw / 2), yaw))
        # warm start: the previous frame's motion is what the tracker starts from
        est.reset()
        est.update(a)
        est._motion = (yaw, np.array([d, 0.0]))
        e = est.update(b)
        assert e.from_flow
        assert e.raw == pytest.approx(d, rel=0.04, abs=0.01)
        assert e.yaw == pytest.approx(yaw, abs=0.004)
        speeds.append(e.speed)
    assert all(b > a for a, b in zip(speeds, speeds[1:], strict=False))


def test_motion_from_rest_is_found_without_a_prediction(canvas):
    a = project_canvas(canvas)
    for d in (0.3, 1.2):
        e = pair_speed(PixelChangeSpeed(calibration=None), a, project_canvas(canvas,
                                                                             pose=(d, 0, 0)))
        assert e.raw == pytest.approx(d, rel=0.05)
        assert e.motion[0] == pytest.approx(d, rel=0.05) and abs(e.motion[1]) < 0.05


def test_overlay_fixed_in_the_view_is_masked(canvas):
    # a HUD box whose digits change every frame, over a static scene
    a, b = project_canvas(canvas), project_canvas(canvas)
    for img, text in ((a, "128"), (b, "731")):
        cv2.rectangle(img, (70, 100), (127, 127), 20, -1)
        cv2.putText(img, text, (74, 122), cv2.FONT_HERSHEY_SIMPLEX, 0.6, 250, 2)
    hud = ViewMask(rects=((70 / 128, 100 / 128, 1.0, 1.0),))
    e = pair_speed(PixelChangeSpeed(mask=hud), a, b)
    assert e.from_flow and e.speed < 0.05


def test_sim_drive_at_steady_speed(oval, chase_cam):
    sim = RaceSim(oval.track)
    sim.reset(s=10.0, speed=15.0)
    est = PixelChangeSpeed(calibration=None)
    car = sim.car
    est.update(chase_cam.render(car.x, car.y, car.heading))
    got, true = [], []
    for _ in range(12):
        v0 = sim.car.speed
        sim.step(0.0, 0.45, 0.0)  # about holds 15 m/s on the straight
        car = sim.car
        e = est.update(chase_cam.render(car.x, car.y, car.heading))
        got.append(e.raw / 0.1)
        true.append(0.5 * (v0 + car.speed))
    np.testing.assert_allclose(got[2:], true[2:], rtol=0.03)


def test_flat_frames_fall_back_to_frame_differencing():
    a = np.full((128, 128), 100, np.uint8)
    b = np.full((128, 128), 100, np.uint8)
    b[90:, :] = 120  # a change, but nothing a tracker can hold on to
    cal = SpeedCalibration(change_scale=10.0, change_bias=0.0)
    e = pair_speed(PixelChangeSpeed(calibration=cal), a, b)
    assert not e.from_flow and e.change > 0 and e.speed == pytest.approx(10.0 * e.change)


def test_fit_linear_recovers_coefficients():
    x = np.linspace(0, 30, 50)
    assert fit_linear(x, 1.5 * x - 2.0) == pytest.approx((1.5, -2.0))
    assert fit_linear(x, 3.0 * x, through_origin=True) == pytest.approx((3.0, 0.0))


def test_bad_arguments():
    with pytest.raises(ValueError, match="dt"):
        PixelChangeSpeed(dt=0.0)
    with pytest.raises(ValueError, match="uint8"):
        PixelChangeSpeed().update(np.zeros((64, 64), np.float64))
