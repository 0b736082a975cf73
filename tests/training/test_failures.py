"""Where and why a failed track was lost, on a circle whose figures are known by hand."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pixeldrive.failures import FailureRecorder
from pixeldrive.sim import CarParams, named_track
from pixeldrive.sim.expert import speed_profile


@pytest.fixture
def recorder(tmp_path) -> FailureRecorder:
    track = named_track("circle")  # R = 100 m, driven counter-clockwise: a left-hand bend
    sim = SimpleNamespace(params=CarParams())
    return FailureRecorder(SimpleNamespace(unwrapped=SimpleNamespace(track=track, sim=sim)),
                           tmp_path)


def test_the_off_is_put_on_speed_or_on_the_line(recorder: FailureRecorder) -> None:
    expert = 3.6 * float(speed_profile(named_track("circle"), CarParams())[0])
    at = {"progress": 0.25, "speed_kmh": 2 * expert, "track_pos": -1.05}

    why = recorder._where_and_why(at, "off_track")
    assert why["why"].startswith("too fast") and why["expert_speed_kmh"] == pytest.approx(expert)
    assert "left-hand bend of radius 100 m" in why["where"] and "25% of the lap" in why["where"]
    # at half the expert's pace: off the right edge of a left bend is its outside
    assert recorder._where_and_why({**at, "speed_kmh": expert / 2}, "off_track")["why"] \
        .startswith("ran wide")
    assert recorder._where_and_why({**at, "speed_kmh": expert / 2, "track_pos": 1.05},
                                   "off_track")["why"].startswith("cut inside")
    assert recorder._where_and_why(at, "stuck")["why"].startswith("stopped")


def test_a_lapped_track_leaves_no_files(recorder: FailureRecorder, tmp_path) -> None:
    step = SimpleNamespace(index=1, obs=np.zeros((4, 8, 8), np.uint8), action=[0.0, 1.0, 0.0],
                           info={"speed": 10.0, "track_pos": 0.1, "progress": 0.5})
    recorder.step(step, None)
    assert recorder.episode_end({"lap_completed": True, "track_seed": 3}) is None
    assert not any(tmp_path.iterdir()) and not recorder.trace
