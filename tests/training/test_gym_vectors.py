"""gym: envs with vector observations end to end: the MLP trunk, a box of actions for the
actor-critics, a discretised box for the DQN family, and the seed paper's stopping rule."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from pixeldrive.config import load_config, validate_config
from pixeldrive.envs.factory import make_env
from pixeldrive.envs.wrappers import DiscretizeBox
from pixeldrive.train import Trainer


def test_discretize_box_by_hand() -> None:
    class Engines(gym.Env):
        action_space = spaces.Box(np.array([-1.0, 0.0], np.float32),
                                  np.array([1.0, 2.0], np.float32))
        observation_space = spaces.Box(-1, 1, (1,), np.float32)

    env = DiscretizeBox(Engines(), bins=3)
    # levels (-1, 0, 1) × (0, 1, 2), the last dimension fastest: index 5 = (0, 2), 7 = (1, 1)
    assert env.action_space.n == 9
    assert env.action(0).tolist() == [-1.0, 0.0] and env.action(8).tolist() == [1.0, 2.0]
    assert env.action(5).tolist() == [0.0, 2.0] and env.action(7).tolist() == [1.0, 1.0]
    with pytest.raises(ValueError, match=r"\[0, 9\)"):
        env.action(9)


def cartpole(**fields) -> dict:
    return {"algorithm": "dqn", "env": {"source": "gym:CartPole-v1"},
            "network": {"state_hidden": [16, 8], "hidden": None}, "num_max_steps": 200,
            "total_steps": 5000, "start_training_at": 32, "target_update_interval": 50,
            "evaluation_samples": 0, "eval_interval": 0, "tensorboard": False,
            "replay_memory": {"memory_size": 1000, "sample_size": 32}, **fields}


def test_the_stopping_rule_reports_episodes_and_steps_to_the_goal(tmp_path: Path) -> None:
    # every CartPole episode returns at least 8, so a goal of 1 over a window of 3 is met
    # at the third episode: converged after 3 episodes and the steps of those three
    cfg = validate_config(cartpole(target_score=1.0, target_window=3))
    result = Trainer(cfg, tmp_path / "run", report=False).train()
    rows = [json.loads(line) for line in (tmp_path / "run" / "episodes.jsonl").open()]
    assert result["stop_reason"] == "target_score" and len(rows) == 3
    assert result["converged"] == {"episodes": 3,
                                   "steps": sum(r["episode_steps"] for r in rows)}
    assert rows[-1]["mean_window"] == pytest.approx(np.mean([r["return"] for r in rows]))


def test_an_unmet_goal_leaves_no_convergence(tmp_path: Path) -> None:
    cfg = validate_config(cartpole(target_score=10_000.0, target_window=2, num_episodes=3))
    result = Trainer(cfg, tmp_path / "run", report=False).train()
    assert result["stop_reason"] == "num_episodes" and result["converged"] is None


@pytest.mark.parametrize("preset,actions", [("seeds/lunar-dqn", spaces.Discrete(25)),
                                            ("seeds/lunar-ddpg", spaces.Box(-1, 1, (2,)))])
def test_the_seed_presets_build_lunar_lander(preset: str, actions: spaces.Space) -> None:
    pytest.importorskip("Box2D", reason="Lunar Lander needs gymnasium[box2d] (the dev extra)")
    cfg = load_config(preset)
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    assert env.observation_space.shape == (8,)
    assert type(env.action_space) is type(actions) and env.action_space.shape == actions.shape
    if cfg.discrete:
        assert env.action_space.n == 25


def test_ddpg_and_fork_run_on_a_box_of_actions(tmp_path: Path) -> None:
    # Pendulum: 3 observations, 1 torque in [-2, 2]; the actor's tanh is scaled onto the box
    for name in ("seeds/lunar-ddpg", "fork"):
        cfg = load_config(name, {"env.source": "gym:Pendulum-v1", "total_steps": 120,
                                 "start_training_at": 40, "num_max_steps": 60,
                                 "tensorboard": False, "strategy.random_start": False,
                                 "replay_memory.sample_size": 32})
        trainer = Trainer(cfg, tmp_path / name.replace("/", "-"), report=False)
        result = trainer.train()
        assert result["updates"] == 81  # one per step from step 40 to 120
        action = trainer.agent.act(np.zeros(3, np.float32), explore=True)
        assert action.shape == (1,) and -2.0 <= action[0] <= 2.0
