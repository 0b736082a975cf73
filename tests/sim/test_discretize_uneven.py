"""`DiscretizeControls` on grids whose three sizes differ, where swapped strides show.

On 13 × 9 × 9 the accel and brake strides are equal, so an index formula with them swapped
still passes; on 5 × 3 × 2 (and 2 × 4 × 3) every index pins the documented order
``index = (i_steer · n_accel + i_accel) · n_brake + i_brake``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from pixeldrive.envs.wrappers import DiscretizeControls, mirror_action


class Controls(gym.Env):
    observation_space = spaces.Box(0, 1, (1,), np.float32)
    action_space = spaces.Box(np.array([-1, 0, 0], np.float32), np.array([1, 1, 1], np.float32))


GRIDS = [(5, 3, 2), (2, 4, 3), (3, 1, 4)]


def test_the_documented_order_on_5x3x2() -> None:
    env = DiscretizeControls(Controls(), 5, 3, 2)
    assert env.action_space == spaces.Discrete(30)
    # steer levels −1, −½, 0, ½, 1; accel 0, ½, 1; brake 0, 1. Index 0: full left, no pedals;
    # brake fastest: index 1 = brake 1; index 2 = accel ½ (stride n_brake = 2);
    # index 6 = steer −½ (stride n_accel·n_brake = 6); (3·3 + 2)·2 + 1 = 23
    expected = {0: (-1, 0, 0), 1: (-1, 0, 1), 2: (-1, 0.5, 0), 5: (-1, 1, 1),
                6: (-0.5, 0, 0), 23: (0.5, 1, 1), 29: (1, 1, 1)}
    for index, controls in expected.items():
        np.testing.assert_array_equal(env.action(index), np.float32(controls))
        assert env.index_of(controls) == index
    # nearest levels: steer 0.3 → ½, accel 0.8 → 1, brake 0.4 → 0
    assert env.index_of((0.3, 0.8, 0.4)) == (3 * 3 + 2) * 2 + 0


@pytest.mark.parametrize("grid", GRIDS)
def test_every_index_round_trips_and_mirrors(grid) -> None:
    env = DiscretizeControls(Controls(), *grid)
    n = int(np.prod(grid))
    assert len(env.table) == n
    mirror = env.mirrored_indices()
    flip = mirror_action(env, discrete=True)
    for index in range(n):
        controls = env.action(index)
        assert env.index_of(controls) == index
        np.testing.assert_array_equal(env.table[index], controls)
        # the mirror image: steer negated, pedals kept, and mirroring twice is the identity
        np.testing.assert_allclose(env.table[mirror[index]], controls * [-1, 1, 1], atol=1e-6)
        assert mirror[mirror[index]] == index
        assert env.index_of(controls * np.float32([-1, 1, 1])) == mirror[index]
    assert sorted(mirror.tolist()) == list(range(n))
    np.testing.assert_array_equal(flip(np.arange(n)), mirror)
