from __future__ import annotations

import math
import signal

import numpy as np
import pytest
from pixeldrive.actuation import (
    DEFAULT_MAX_STEER_RATE,
    ActuatorClosedError,
    Controls,
    NullActuator,
    RecordingActuator,
    make_actuator,
    release_all,
    safety,
)
from pixeldrive.actuation.base import Actuator


class FailingNeutral(RecordingActuator):
    """Applies commands but fails when asked to go neutral."""

    def _apply(self, controls: Controls) -> None:
        if controls.is_neutral and self.records:
            raise OSError("device unplugged")
        super()._apply(controls)


# -- rate limit -------------------------------------------------------------


def test_steer_jump_in_10ms_moves_only_rate_times_dt(clock) -> None:
    with RecordingActuator(clock=clock) as act:
        clock.advance(1.0)
        assert act.send(Controls(-1.0, 0.0, 0.0)).steer == -1.0
        clock.advance(0.01)
        applied = act.send(Controls(1.0, 0.0, 0.0))
        assert applied.steer == pytest.approx(-1.0 + DEFAULT_MAX_STEER_RATE * 0.01)
        assert act.records[-1].controls == applied


def test_custom_rate_and_convergence(clock) -> None:
    with RecordingActuator(clock=clock, max_steer_rate=2.0) as act:
        steers = []
        for _ in range(6):
            clock.advance(0.1)
            steers.append(act.send(Controls(1.0, 0.0, 0.0)).steer)
        assert steers == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0, 1.0])


def test_rate_limit_leaves_pedals_alone(clock) -> None:
    with RecordingActuator(clock=clock) as act:
        clock.advance(0.001)
        applied = act.send(Controls(1.0, 1.0, 1.0))
        assert applied.steer == pytest.approx(DEFAULT_MAX_STEER_RATE * 0.001)
        assert (applied.accel, applied.brake) == (1.0, 1.0)


def test_no_time_elapsed_means_no_steer_change(clock) -> None:
    with RecordingActuator(clock=clock) as act:
        assert act.send(Controls(1.0, 0.0, 0.0)).steer == 0.0
        clock.advance(-5.0)
        assert act.send(Controls(-1.0, 0.0, 0.0)).steer == 0.0


def test_rate_limit_none_disables(clock) -> None:
    with RecordingActuator(clock=clock, max_steer_rate=None) as act:
        assert act.send(Controls(-1.0, 0.0, 0.0)).steer == -1.0
        assert act.send(Controls(1.0, 0.0, 0.0)).steer == 1.0


def test_neutral_centres_at_once_and_limiting_restarts_from_centre(clock) -> None:
    with RecordingActuator(clock=clock) as act:
        clock.advance(1.0)
        act.send(Controls(1.0, 0.5, 0.0))
        clock.advance(0.001)
        act.neutral()
        assert act.last_applied == Controls.NEUTRAL
        clock.advance(0.01)
        assert act.send(Controls(-1.0, 0.0, 0.0)).steer == pytest.approx(-0.08)


@pytest.mark.parametrize("rate", [0.0, -1.0, math.nan, math.inf])
def test_invalid_rate_is_rejected(rate: float) -> None:
    with pytest.raises(ValueError, match="max_steer_rate"):
        RecordingActuator(max_steer_rate=rate)


# -- send -------------------------------------------------------------------


def test_send_clips_array_like_input() -> None:
    with RecordingActuator(max_steer_rate=None) as act:
        assert act.send([5.0, 2.0, -1.0]) == Controls(1.0, 1.0, 0.0)
        assert act.send(np.array([-0.5, 0.5, 0.25], dtype=np.float32)) == Controls(-0.5, 0.5, 0.25)


def test_send_nan_raises_and_applies_nothing() -> None:
    with RecordingActuator(max_steer_rate=None) as act:
        act.send(Controls(0.5, 0.5, 0.0))
        with pytest.raises(ValueError, match="accel"):
            act.send([0.0, math.nan, 0.0])
        assert act.controls == [Controls(0.5, 0.5, 0.0)]


def test_records_carry_clock_timestamps(clock) -> None:
    with RecordingActuator(clock=clock, max_steer_rate=None) as act:
        clock.advance(0.5)
        act.send(Controls(0.0, 1.0, 0.0))
        clock.advance(0.25)
        act.send(Controls(0.0, 0.0, 1.0))
        assert [r.time for r in act.records] == [0.5, 0.75]


def test_null_actuator_limits_but_keeps_nothing(clock) -> None:
    with NullActuator(clock=clock) as act:
        clock.advance(0.01)
        assert act.send(Controls(1.0, 1.0, 0.0)).steer == pytest.approx(0.08)
        assert act.records == []


# -- lifecycle --------------------------------------------------------------


def test_exception_inside_with_goes_neutral_then_closes() -> None:
    act = RecordingActuator(max_steer_rate=None)
    with pytest.raises(RuntimeError, match="policy crashed"), act:
        act.send(Controls(-1.0, 1.0, 0.0))
        raise RuntimeError("policy crashed")
    assert act.controls == [Controls(-1.0, 1.0, 0.0), Controls.NEUTRAL]
    assert act.closed and act.released


def test_close_goes_neutral_and_is_idempotent() -> None:
    act = RecordingActuator(max_steer_rate=None)
    act.send(Controls(0.3, 0.0, 0.7))
    act.close()
    act.close()
    assert act.controls == [Controls(0.3, 0.0, 0.7), Controls.NEUTRAL]
    assert act.released


def test_send_after_close_raises_clear_error() -> None:
    act = RecordingActuator()
    act.close()
    with pytest.raises(ActuatorClosedError, match="closed"):
        act.send(Controls.NEUTRAL)
    act.neutral()
    assert act.controls == [Controls.NEUTRAL]


def test_close_frees_device_even_if_neutral_fails() -> None:
    act = FailingNeutral(max_steer_rate=None)
    act.send(Controls(0.0, 1.0, 0.0))
    with pytest.raises(OSError, match="unplugged"):
        act.close()
    assert act.closed and act.released
    assert act not in safety.live_actuators()


def test_actuator_is_abstract() -> None:
    with pytest.raises(TypeError):
        Actuator()  # type: ignore[abstract]


# -- safety net -------------------------------------------------------------


def test_registry_tracks_open_actuators_and_installs_signal_handlers() -> None:
    a, b = RecordingActuator(), RecordingActuator()
    try:
        assert a in safety.live_actuators() and b in safety.live_actuators()
        installed = safety.signal_handlers_installed()
        assert installed == {int(s): True for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP,
                                                    signal.SIGQUIT)}
    finally:
        a.close()
    assert a not in safety.live_actuators() and b in safety.live_actuators()
    b.close()


def test_release_all_neutralises_every_live_actuator_despite_failures() -> None:
    a = RecordingActuator(max_steer_rate=None)
    bad = FailingNeutral(max_steer_rate=None)
    c = RecordingActuator(max_steer_rate=None)
    try:
        for act in (a, bad, c):
            act.send(Controls(1.0, 1.0, 0.0))
        errors = release_all()
        assert len(errors) == 1 and isinstance(errors[0], OSError)
        assert a.last_applied == Controls.NEUTRAL and a.records[-1].controls.is_neutral
        assert c.records[-1].controls.is_neutral
        assert not a.closed and not c.closed
    finally:
        a.close()
        c.close()
        with pytest.raises(OSError):
            bad.close()


# -- make_actuator ----------------------------------------------------------


def test_make_actuator_by_name_passes_kwargs(clock) -> None:
    act = make_actuator(" Recording ", clock=clock, max_steer_rate=None)
    try:
        assert type(act) is RecordingActuator
        assert act.send([-1.0, 0.0, 0.0]).steer == -1.0
    finally:
        act.close()
    with make_actuator("null") as null:
        assert type(null) is NullActuator


def test_make_actuator_unknown_name_lists_valid_names() -> None:
    with pytest.raises(ValueError) as info:
        make_actuator("joystick")
    message = str(info.value)
    assert "joystick" in message
    for name in ("xtest", "uinput", "vjoy", "vgamepad", "recording", "null"):
        assert name in message


def test_clock_stepping_back_then_forward_grants_no_extra_steer(clock) -> None:
    # a clock set back 50 s and then running on: 10 ms really passed after the step back,
    # so the steer may move rate x 10 ms, not rate x 50 s
    clock.advance(100.0)
    with RecordingActuator(clock=clock) as act:
        act.send((0.0, 0.0, 0.0))
        clock.advance(-50.0)
        assert act.send((1.0, 0.0, 0.0)).steer == 0.0
        clock.advance(50.01)
        assert act.send((1.0, 0.0, 0.0)).steer == pytest.approx(0.08)


def test_default_clock_is_monotonic() -> None:
    import inspect
    import time

    from pixeldrive.actuation.base import Actuator

    assert inspect.signature(Actuator.__init__).parameters["clock"].default is time.monotonic
