"""An exported ONNX policy drives the sim: on the shipped agents' own episodes its actions are
the torch policy's, step for step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pixeldrive.envs.factory import make_env
from pixeldrive.episodes import run_episodes
from pixeldrive.export import export_model, onnx_policy, policy_graph
from pixeldrive.saved import load_agent

MAX_STEPS = 200


def torch_fp32(agent):
    """The agent's float32 network (what the graph is), acting as `agent.greedy()` does."""
    import torch

    graph = policy_graph(agent)

    def act(obs: np.ndarray):
        with torch.no_grad():
            out = graph(torch.from_numpy(obs[None]))
        return int(out[1][0]) if agent.discrete else out[0].numpy().astype(np.float32)
    return act


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ["pretrained", "pretrained/d3qn-scratch"])
def test_the_onnx_policy_acts_as_the_torch_one_on_sim_episodes(name: str, tmp_path: Path) -> None:
    export_model(name, tmp_path, "onnx")
    cfg, agent, _ = load_agent(name)
    env = make_env(cfg.env, cfg.discrete, MAX_STEPS, evaluation=True, track_seeds=[1000, 1005])
    onnx_act, torch_act = onnx_policy(tmp_path), torch_fp32(agent)
    pairs = []

    def both(obs: np.ndarray):
        pairs.append((onnx_act(obs), torch_act(obs)))
        return pairs[-1][1]  # torch drives, so both see the same frames all episode long

    stats = run_episodes(env, both, 2, seed=0, options=None)
    assert [s.steps for s in stats] == [MAX_STEPS, MAX_STEPS]  # it drives, not crashes out
    if agent.discrete:
        assert all(isinstance(o, int) and o == t for o, t in pairs)
        assert len({t for _, t in pairs}) > 1  # the choices vary along the drive
    else:
        got, want = np.array([o for o, _ in pairs]), np.array([t for _, t in pairs])
        assert got.dtype == np.float32 and np.abs(got - want).max() <= 1e-4
        assert want[:, 0].std() > 0.01
    # and on its own it drives run_episodes as far as torch does within these steps
    alone = run_episodes(env, onnx_act, 1, seed=0)[0]
    assert alone.steps == MAX_STEPS and alone.info["laps_done"] > 0.1
    env.close()


def test_a_folder_without_an_onnx_graph_is_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="policy.onnx does not exist.*--format onnx"):
        onnx_policy(tmp_path)
