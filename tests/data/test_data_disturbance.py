"""ControlDisturbance: recordings keep the commanded controls while the car gets noisy ones."""

import gymnasium as gym
import numpy as np
import pytest

import pixeldrive  # noqa: F401
from pixeldrive.cli import main
from pixeldrive.data import Dataset
from pixeldrive.envs import ControlDisturbance


class _Echo(gym.Env):
    """Remembers the last action it was given."""

    observation_space = gym.spaces.Box(0, 255, (1, 8, 8), np.uint8)
    action_space = gym.spaces.Box(np.array([-1, 0, 0], np.float32),
                                  np.array([1, 1, 1], np.float32))

    def reset(self, *, seed=None, options=None):
        return np.zeros((1, 8, 8), np.uint8), {}

    def step(self, action):
        self.last = np.asarray(action)
        return np.zeros((1, 8, 8), np.uint8), 0.0, False, False, {}


def test_noise_has_the_stationary_deviation_and_drifts_slowly():
    env = ControlDisturbance(_Echo(), sigma=(0.2, 0.05, 0.0), theta=0.1, seed=3)
    env.reset()
    cmd = np.array([0.0, 0.5, 0.5], np.float32)
    got, executed = [], []
    for _ in range(20000):
        _, _, _, _, info = env.step(cmd)
        got.append(env.env.last.copy())
        executed.append([info["executed_steer"], info["executed_accel"], info["executed_brake"]])
    got, executed = np.array(got), np.array(executed)
    assert np.allclose(got, executed, atol=1e-6)
    dev = got - cmd
    assert abs(dev[:, 0].std() - 0.2) < 0.03 and abs(dev[:, 1].std() - 0.05) < 0.01
    assert np.all(dev[:, 2] == 0.0)
    # an OU process: neighbouring steps are strongly correlated (1 − θ), unlike white noise
    lag1 = np.corrcoef(dev[:-1, 0], dev[1:, 0])[0, 1]
    assert 0.85 < lag1 < 0.95


def test_executed_controls_stay_in_the_action_space():
    env = ControlDisturbance(_Echo(), sigma=(3.0, 3.0, 3.0), seed=0)
    env.reset()
    for _ in range(500):
        env.step(np.array([1.0, 1.0, 0.0], np.float32))
        a = env.env.last
        assert -1.0 <= a[0] <= 1.0 and 0.0 <= a[1] <= 1.0 and 0.0 <= a[2] <= 1.0


@pytest.mark.parametrize("kwargs", [{"sigma": (-0.1, 0, 0)}, {"sigma": (np.nan, 0, 0)},
                                    {"theta": 0.0}, {"theta": 1.5}])
def test_bad_settings_are_refused(kwargs):
    with pytest.raises(ValueError, match="disturbance"):
        ControlDisturbance(_Echo(), **kwargs)


def test_recorded_expert_commands_differ_from_what_the_car_got(tmp_path):
    out, calm = str(tmp_path / "d"), str(tmp_path / "calm")
    base = ["record", "--track-seed", "oval", "--max-steps", "120", "--seed", "1"]
    assert main([*base, "--out", out, "--disturb", "0.3"]) == 0
    assert main([*base, "--out", calm]) == 0
    ep, ref = next(Dataset(out).episodes()), next(Dataset(calm).episodes())
    executed = np.array([ep.info(t + 1)["executed_steer"] for t in range(ep.steps)])
    assert np.abs(executed - ep.actions[:, 0]).max() > 0.1  # the car got other controls...
    pos = np.array([abs(ep.info(t)["track_pos"]) for t in range(ep.steps)])
    ref_pos = np.array([abs(ref.info(t)["track_pos"]) for t in range(ref.steps)])
    assert pos.mean() > 2 * ref_pos.mean()  # ...so it strayed from the expert's line...
    # ...and the stored commands are the expert's answers there: left of the line
    # (track_pos > 0) it steers right (steer > 0), back towards it
    signed = [ep.info(t)["track_pos"] for t in range(ep.steps)]
    assert np.corrcoef(signed, ep.actions[:, 0])[0, 1] > 0.5
    assert ep.meta["disturbance"] == [0.3, 0.0, 0.0]


def test_disturb_argument_is_checked(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["record", "--out", str(tmp_path / "d"), "--disturb", "0.3,0.1"])
    assert "steer" in capsys.readouterr().err
