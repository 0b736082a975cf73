from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pixeldrive.actuation import Controls, DutyCycleScheduler, KeyBindings

PERIOD = 0.1
STEP = 1e-4  # 1000 samples per period


def held_fraction(scheduler: DutyCycleScheduler, controls: Controls, key: str) -> float:
    """Fraction of 10 simulated periods, sampled evenly, during which ``key`` is down."""
    times = np.arange(0.0, 10 * scheduler.period, STEP) + 12.345
    return sum(key in scheduler.keys_down(float(t), controls) for t in times) / len(times)


@pytest.mark.parametrize("value", [0.0, 0.3, 0.5, 1.0])
def test_accel_and_brake_are_held_their_value_of_each_period(value: float) -> None:
    s = DutyCycleScheduler(period=PERIOD)
    assert held_fraction(s, Controls(0.0, value, 0.0), "Up") == pytest.approx(value, abs=0.005)
    assert held_fraction(s, Controls(0.0, 0.0, value), "Down") == pytest.approx(value, abs=0.005)


@pytest.mark.parametrize("value", [0.0, 0.3, 0.5, 1.0])
def test_steer_magnitude_is_the_duty_of_the_side_key(value: float) -> None:
    s = DutyCycleScheduler(period=PERIOD)
    assert held_fraction(s, Controls(-value, 0.0, 0.0), "Left") == pytest.approx(value, abs=0.005)
    assert held_fraction(s, Controls(-value, 0.0, 0.0), "Right") == 0.0
    assert held_fraction(s, Controls(value, 0.0, 0.0), "Right") == pytest.approx(value, abs=0.005)
    assert held_fraction(s, Controls(value, 0.0, 0.0), "Left") == 0.0


def test_fraction_holds_for_irregular_sampling() -> None:
    rng = random.Random(7)
    s = DutyCycleScheduler(period=0.05)
    times = [rng.uniform(0.0, 100.0) for _ in range(20000)]
    down = sum("Up" in s.keys_down(t, Controls(0.0, 0.3, 0.0)) for t in times)
    assert down / len(times) == pytest.approx(0.3, abs=0.02)


def test_key_is_held_for_the_first_part_of_the_period_from_origin() -> None:
    s = DutyCycleScheduler(period=0.2, origin=1.0)
    c = Controls(0.0, 0.25, 0.0)
    assert "Up" in s.keys_down(1.0, c)
    assert "Up" in s.keys_down(1.049, c)
    assert "Up" not in s.keys_down(1.051, c)
    assert "Up" not in s.keys_down(1.199, c)
    assert "Up" in s.keys_down(1.2001, c)


def test_neutral_presses_nothing_and_full_values_hold_continuously() -> None:
    s = DutyCycleScheduler()
    full = Controls(-1.0, 1.0, 1.0)
    for t in np.linspace(0.0, 1.0, 997):
        assert s.keys_down(float(t), Controls.NEUTRAL) == frozenset()
        assert s.keys_down(float(t), full) == {"Left", "Up", "Down"}


@given(
    st.floats(-1.0, 1.0),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1e6, allow_nan=False),
)
def test_left_and_right_are_never_down_together(steer, accel, brake, t) -> None:
    down = DutyCycleScheduler().keys_down(t, Controls(steer, accel, brake))
    assert not {"Left", "Right"} <= down
    if steer == 0.0:
        assert not down & {"Left", "Right"}
    if accel == 0.0:
        assert "Up" not in down


def test_custom_bindings_are_used() -> None:
    keys = KeyBindings(left="a", right="d", accel="w", brake="s")
    s = DutyCycleScheduler(keys)
    assert s.keys_down(0.0, Controls(-1.0, 1.0, 0.0)) == {"a", "w"}
    assert s.keys_down(0.0, Controls(1.0, 0.0, 1.0)) == {"d", "s"}


def test_bindings_must_be_distinct_and_non_empty() -> None:
    with pytest.raises(ValueError, match="different"):
        KeyBindings(accel="space", brake="space")
    with pytest.raises(ValueError, match="left"):
        KeyBindings(left="")


@pytest.mark.parametrize("period", [0.0, -0.1, float("nan")])
def test_period_must_be_positive(period: float) -> None:
    with pytest.raises(ValueError, match="period"):
        DutyCycleScheduler(period=period)


def test_phase_stays_below_one() -> None:
    s = DutyCycleScheduler(period=0.1)
    for t in (0.3 - 1e-17, 0.7, 1e9 + 0.0999999999, 123.4):
        assert 0.0 <= s.phase(t) < 1.0
