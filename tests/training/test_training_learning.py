"""Every algorithm learns the bar-side task through the whole pipeline: `source: gym:<id>`,
preprocessing, replay, updates, checkpoint, and the agent loaded back from the run folder."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from training_testlib import EPISODE_STEPS, greedy_accuracy, make_config

from pixeldrive.envs.factory import make_env
from pixeldrive.saved import load_agent
from pixeldrive.train import Trainer

ALGORITHMS = ("dqn", "ddqn", "d3qn", "ddpg", "td3")
STEPS = 800
START = 100
GAMMA = 0.5


def steer_of(cfg, agent):
    """obs -> the steer value the agent's greedy action sends to the env."""
    if cfg.discrete:
        table = make_env(cfg.env, True, cfg.num_max_steps).table
        return lambda obs: float(table[agent.act(obs, explore=False)][0])
    return lambda obs: float(agent.act(obs, explore=False)[0])


@torch.no_grad()
def greedy_q(cfg, agent, obs: np.ndarray) -> float:
    o = torch.from_numpy(obs[None])
    if cfg.discrete:
        return float(agent.online(o).max())
    ac = agent.ac
    q = ac.critic(o, ac.actor(o))
    return float((q[0] if isinstance(q, tuple) else q).squeeze())


def fresh_observations(cfg, n: int, seed: int) -> list[np.ndarray]:
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    obs, _ = env.reset(seed=seed)
    out = []
    for _ in range(n):
        out.append(obs)
        obs, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            obs, _ = env.reset()
    return out


def test_the_task_needs_the_newest_frame() -> None:
    """A blind policy scores at chance; reading the newest frame solves it, an older one not."""

    def side_of(frame: np.ndarray) -> float:
        half = frame.shape[1] // 2
        return 1.0 if frame[:, half:].mean() > frame[:, :half].mean() else -1.0

    assert 0.4 <= greedy_accuracy(lambda obs: 1.0) <= 0.6
    assert 0.4 <= greedy_accuracy(lambda obs: -1.0) <= 0.6
    assert greedy_accuracy(lambda obs: 0.0) == 0.0
    assert greedy_accuracy(lambda obs: side_of(obs[-1])) == 1.0
    assert 0.4 <= greedy_accuracy(lambda obs: side_of(obs[0])) <= 0.6


@pytest.mark.timeout(300)
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_each_algorithm_learns_the_bar_side_task(algorithm: str, run_dir) -> None:
    cfg = make_config(algorithm, total_steps=STEPS, start_training_at=START,
                      discount_factor=GAMMA, evaluation_samples=2,
                      **{"strategy.epsilon_decay": 1.0 / 400})
    result = Trainer(cfg, run_dir).train()
    assert result["stop_reason"] == "total_steps"
    assert result["steps"] == STEPS
    assert result["episodes"] == STEPS // EPISODE_STEPS
    # one update per step from `start_training_at` on (training_interval 1)
    assert result["updates"] == STEPS - START + 1

    # the agent as saved, not the object that trained it
    loaded_cfg, agent, _ = load_agent(str(run_dir))
    assert loaded_cfg.algorithm == algorithm
    accuracy = greedy_accuracy(steer_of(loaded_cfg, agent), n=300, stack=cfg.env.stack,
                               size=cfg.env.size)
    assert accuracy >= 0.9, f"{algorithm}: greedy accuracy {accuracy:.2f} on fresh frames"

    # rewards of +1 forever, discounted by 0.5 and bootstrapped through truncations: Q = 2
    qs = [greedy_q(loaded_cfg, agent, o) for o in fresh_observations(cfg, 60, seed=777)]
    assert 1.5 <= float(np.mean(qs)) <= 2.7, f"{algorithm}: mean greedy Q {np.mean(qs):.2f}"

    # the held-out evaluation the trainer ran at the end saw the same skill
    ev = result["last_eval"]
    assert ev["episodes"] == 2 and ev["steps"] == STEPS
    assert ev["mean_return"] >= 0.6 * EPISODE_STEPS


@pytest.mark.timeout(300)
@pytest.mark.parametrize("algorithm", ["d3qn", "td3"])
def test_random_flip_still_learns_the_mirror_symmetric_bar_task(algorithm: str, run_dir) -> None:
    """The bar task is its own mirror image (bar on the left, steer left); half of each batch
    flipped with a wrongly mapped action would teach the opposite side half the time."""
    cfg = make_config(algorithm, total_steps=STEPS, start_training_at=START,
                      discount_factor=GAMMA, evaluation_samples=0,
                      **{"strategy.epsilon_decay": 1.0 / 400, "replay_memory.random_flip": True})
    trainer = Trainer(cfg, run_dir)
    assert trainer.replay.mirror_action is not None
    trainer.train()
    loaded_cfg, agent, _ = load_agent(str(run_dir))
    accuracy = greedy_accuracy(steer_of(loaded_cfg, agent), n=300, stack=cfg.env.stack,
                               size=cfg.env.size)
    assert accuracy >= 0.9, f"{algorithm}: greedy accuracy {accuracy:.2f} on fresh frames"
