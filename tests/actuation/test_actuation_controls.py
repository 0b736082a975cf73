from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pixeldrive.actuation import Controls


def test_neutral_is_all_zero() -> None:
    assert Controls.NEUTRAL == Controls(0.0, 0.0, 0.0)
    assert Controls.NEUTRAL.is_neutral
    assert not Controls(0.0, 0.1, 0.0).is_neutral


def test_constructor_rejects_out_of_range_and_names_the_field() -> None:
    with pytest.raises(ValueError, match="steer"):
        Controls(-1.5, 0.0, 0.0)
    with pytest.raises(ValueError, match="accel"):
        Controls(0.0, 1.01, 0.0)
    with pytest.raises(ValueError, match="brake"):
        Controls(0.0, 0.0, -0.2)


def test_frozen() -> None:
    c = Controls(0.1, 0.2, 0.3)
    with pytest.raises(AttributeError):
        c.steer = 0.5  # type: ignore[misc]


def test_clipped_clips_each_field_into_range() -> None:
    assert Controls.clipped(-3.0, 2.0, -1.0) == Controls(-1.0, 1.0, 0.0)
    assert Controls.clipped(3.0, -2.0, 7.0) == Controls(1.0, 0.0, 1.0)
    assert Controls.clipped(0.25, 0.5, 0.75) == Controls(0.25, 0.5, 0.75)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("field", ["steer", "accel", "brake"])
def test_non_finite_values_raise_naming_the_field(field: str, bad: float) -> None:
    values = {"steer": 0.0, "accel": 0.0, "brake": 0.0, field: bad}
    with pytest.raises(ValueError, match=field):
        Controls.clipped(**values)
    with pytest.raises(ValueError, match=field):
        Controls.from_array([values["steer"], values["accel"], values["brake"]])
    with pytest.raises(ValueError, match=field):
        Controls(**values)


def test_from_array_accepts_lists_tuples_and_arrays() -> None:
    expected = Controls(-0.5, 0.25, 1.0)
    assert Controls.from_array([-0.5, 0.25, 1.0]) == expected
    assert Controls.from_array((-0.5, 0.25, 1.0)) == expected
    assert Controls.from_array(np.array([[-0.5, 0.25, 1.0]], dtype=np.float32)) == expected


def test_from_array_clips() -> None:
    assert Controls.from_array(np.array([-9.0, 9.0, 9.0])) == Controls(-1.0, 1.0, 1.0)


@pytest.mark.parametrize("bad", [[0.0, 1.0], [0.0, 0.0, 0.0, 0.0], [], "abc", [None, 0, 0]])
def test_from_array_rejects_wrong_shapes_and_non_numbers(bad: object) -> None:
    with pytest.raises(ValueError):
        Controls.from_array(bad)  # type: ignore[arg-type]


def test_as_array_is_float32_of_shape_3() -> None:
    a = Controls(-0.5, 0.25, 1.0).as_array()
    assert a.dtype == np.float32
    assert a.shape == (3,)
    np.testing.assert_array_equal(a, np.array([-0.5, 0.25, 1.0], dtype=np.float32))


def test_numpy_scalars_are_stored_as_python_floats() -> None:
    c = Controls(np.float32(0.5), np.float64(0.25), 1)
    assert all(type(v) is float for v in (c.steer, c.accel, c.brake))
    assert hash(c) == hash(Controls(0.5, 0.25, 1.0))


finite = st.floats(allow_nan=False, allow_infinity=False)


@given(finite, finite, finite)
def test_clipped_is_always_in_range_and_idempotent(s: float, a: float, b: float) -> None:
    c = Controls.clipped(s, a, b)
    assert -1.0 <= c.steer <= 1.0
    assert 0.0 <= c.accel <= 1.0
    assert 0.0 <= c.brake <= 1.0
    assert Controls.clipped(c.steer, c.accel, c.brake) == c
    assert Controls.from_array([s, a, b]) == c
