"""The on-ramp for other libraries: `python -m pixeldrive`, Race-v0's spec, the symmetric action
box, and the SB3, CleanRL and rl-zoo snippets of docs/ecosystem.md, run as written."""

from __future__ import annotations

import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import pixeldrive
from pixeldrive.envs.race import RaceEnv
from pixeldrive.envs.wrappers import SymmetricActions

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "ecosystem.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def block_with(marker: str) -> str:
    (block,) = [b for b in python_blocks() if marker in b]
    return block


def test_python_m_pixeldrive_runs_the_cli() -> None:
    out = subprocess.run([sys.executable, "-m", "pixeldrive", "--version"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"pixeldrive {pixeldrive.__version__}"


def test_race_v0_has_its_episode_limit_in_its_spec() -> None:
    env = gym.make("pixeldrive/Race-v0")
    assert env.spec.max_episode_steps == pixeldrive.RACE_MAX_STEPS
    assert env.unwrapped.max_steps == pixeldrive.RACE_MAX_STEPS  # the env truncates there too
    assert RaceEnv().max_steps == pixeldrive.RACE_MAX_STEPS
    env.close()


def test_symmetric_actions_maps_the_box_onto_the_controls() -> None:
    env = SymmetricActions(gym.make("pixeldrive/Race-v0", track_seed="oval"))
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    # by hand: steer unchanged, pedals (a + 1) / 2
    assert np.allclose(env.action(np.array([-0.5, -1.0, 1.0], np.float32)), [-0.5, 0.0, 1.0])
    assert np.allclose(env.action(np.array([1.0, 0.0, -0.5], np.float32)), [1.0, 0.5, 0.25])
    env.close()


def test_sb3_check_env_warns_of_the_raw_box_and_not_of_the_wrapped_one() -> None:
    from stable_baselines3.common.env_checker import check_env

    def warnings_of(env) -> list[str]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env, warn=True)
        return [str(w.message) for w in caught]

    raw = gym.make("pixeldrive/Race-v0", track_seed="oval").unwrapped
    assert any("symmetric and normalized Box" in m for m in warnings_of(raw))
    wrapped = SymmetricActions(gym.make("pixeldrive/Race-v0", track_seed="oval"))
    assert warnings_of(wrapped) == []


def test_the_sb3_snippet_trains_and_predicts(tmp_path: Path, monkeypatch) -> None:
    code = block_with("from stable_baselines3 import TD3")
    small = code
    for big, tiny in (("buffer_size=50_000", "buffer_size=300"),
                      ("learning_starts=5_000", "learning_starts=180"),
                      ("batch_size=64", "batch_size=16"),
                      ("total_timesteps=100_000", "total_timesteps=200"),
                      ("verbose=1", "verbose=0")):
        assert big in small
        small = small.replace(big, tiny)
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        exec(compile(small, str(DOC), "exec"), scope)
    assert not [w for w in caught if "symmetric" in str(w.message)]
    assert scope["model"].num_timesteps == 200
    assert scope["model"]._n_updates > 0  # it learned, from step 180 on
    assert (tmp_path / "td3-race.zip").is_file()
    assert scope["action"].shape == (3,) and np.all(np.abs(scope["action"]) <= 1.0)


def test_the_cleanrl_snippet_makes_a_vector_env_that_steps() -> None:
    scope: dict = {}
    exec(compile(block_with("def make_env"), str(DOC), "exec"), scope)
    envs = scope["envs"]
    obs, _ = envs.reset(seed=1)
    assert obs.shape == (1, 4, 128, 128) and obs.dtype == np.uint8
    for _ in range(5):
        obs, reward, term, trunc, info = envs.step(envs.action_space.sample())
    assert obs.shape == (1, 4, 128, 128)
    envs.close()


def test_the_zoo_hyperparameters_build_an_sb3_td3() -> None:
    """What rl-zoo does with the file: its own keys taken out, the wrapper imported by name,
    the kwargs strings evaluated, the rest handed to TD3."""
    import importlib

    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    params = yaml.safe_load((ROOT / "configs" / "zoo" / "td3.yml").read_text())
    hp = dict(params["pixeldrive/Race-v0"])
    env = gym.make("pixeldrive/Race-v0", track_seed="oval")
    for path in hp.pop("env_wrapper"):
        module, _, name = path.rpartition(".")
        env = getattr(importlib.import_module(module), name)(env)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    assert hp.pop("n_timesteps") > 0
    sigma = hp.pop("noise_std")
    assert hp.pop("noise_type") == "normal"
    hp["replay_buffer_kwargs"] = eval(hp["replay_buffer_kwargs"])
    hp["buffer_size"] = 100  # the file's 100k would reserve gigabytes here
    noise = NormalActionNoise(np.zeros(3), sigma * np.ones(3))
    model = TD3(hp.pop("policy"), env, action_noise=noise, **hp)
    assert model.learning_rate == pytest.approx(3e-4) and model.policy_delay == 2
    env.close()



@pytest.mark.timeout(300)
def test_sb3_td3_runs_a_thousand_steps_on_the_wrapped_env_without_a_warning() -> None:
    from stable_baselines3 import TD3

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = SymmetricActions(gym.make("pixeldrive/Race-v0", track_seed="oval"))
        # learning_starts past the run: the random warm-up only, so 1,000 steps stay cheap,
        # and every episode end and buffer write of the doc's settings is exercised
        model = TD3("CnnPolicy", env, buffer_size=1_200, learning_starts=5_000, batch_size=16,
                    optimize_memory_usage=True,
                    replay_buffer_kwargs={"handle_timeout_termination": False}, verbose=0)
        model.learn(total_timesteps=1_000)
        env.close()
    assert model.num_timesteps == 1_000 and model.replay_buffer.size() == 1_000
    assert [f"{w.category.__name__}: {w.message}" for w in caught] == []
