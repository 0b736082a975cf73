"""ONNX and TorchScript exports: the same answers as the torch policy on real sim frames, and a
model card that says what goes in and comes out."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch

from pixeldrive.agents import make_agent
from pixeldrive.cli import main
from pixeldrive.config import load_config
from pixeldrive.export import (
    expert_observations,
    export_model,
    export_policy_graph,
    policy_graph,
)
from pixeldrive.saved import load_agent

FRAMES = 120


@pytest.fixture(scope="module")
def sim_frames() -> np.ndarray:
    return expert_observations(FRAMES)


def tiny_agent(preset: str):
    """An untrained agent of a preset, at a quarter of the encoder's width (the graph's ops are
    the same, the test is quicker)."""
    cfg = load_config(preset, {"network.width": 0.25, "network.precision": "fp32"})
    n_actions = cfg.env.discrete.n_actions if cfg.discrete else None
    agent = make_agent(cfg, (4, 128, 128), n_actions, "cpu", np.random.default_rng(0))
    agent.train_mode(False)
    return agent


def onnx_run(path: Path, obs: np.ndarray) -> list[np.ndarray]:
    return ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(
        None, {"obs": obs})


@pytest.mark.parametrize("preset", ["td3", "ddpg"])
def test_a_continuous_actor_in_onnx_matches_torch(preset: str, sim_frames: np.ndarray,
                                                  tmp_path: Path) -> None:
    agent = tiny_agent(preset)
    path = export_policy_graph(agent, (4, 128, 128), torch.uint8, tmp_path / "p.onnx", "onnx")
    (controls,) = onnx_run(path, sim_frames)
    expected = agent.greedy_actions(sim_frames)
    assert controls.shape == (FRAMES, 3) and controls.dtype == np.float32
    assert np.abs(controls - expected).max() <= 1e-4
    assert controls[:, 0].std() > 0  # the frames differ, and so do the answers


@pytest.mark.parametrize("preset", ["dqn", "d3qn"])
def test_a_q_network_in_onnx_gives_its_q_values_and_the_same_argmax(
        preset: str, sim_frames: np.ndarray, tmp_path: Path) -> None:
    agent = tiny_agent(preset)
    path = export_policy_graph(agent, (4, 128, 128), torch.uint8, tmp_path / "q.onnx", "onnx")
    q, action = onnx_run(path, sim_frames)
    with torch.no_grad():
        expected_q = agent.policy_module()(torch.from_numpy(sim_frames)).numpy()
    assert q.shape == (FRAMES, 1053) and action.dtype == np.int64
    assert np.abs(q - expected_q).max() <= 1e-4
    assert np.array_equal(action, agent.greedy_actions(sim_frames))
    assert np.array_equal(action, q.argmax(1))


def test_torchscript_matches_torch(sim_frames: np.ndarray, tmp_path: Path) -> None:
    agent = tiny_agent("d3qn")
    path = export_policy_graph(agent, (4, 128, 128), torch.uint8, tmp_path / "q.pt",
                               "torchscript")
    q, action = torch.jit.load(str(path))(torch.from_numpy(sim_frames))
    assert np.array_equal(action.numpy(), agent.greedy_actions(sim_frames))


def test_the_shipped_agent_exports_with_its_card(sim_frames: np.ndarray, tmp_path: Path) -> None:
    out = tmp_path / "onnx"
    assert main(["export", "pretrained", "--out", str(out), "--format", "onnx"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["README.md", "config.yaml", "policy.onnx"]
    (controls,) = onnx_run(out / "policy.onnx", sim_frames)
    _, agent, _ = load_agent("pretrained")
    # the graph is float32; the agent runs its encoder under bf16 where the CPU has it
    # natively (precision: auto), so the reference is its float32 network
    with torch.no_grad():
        expected = policy_graph(agent)(torch.from_numpy(sim_frames)).numpy()
    assert np.abs(controls - expected).max() <= 1e-4
    card = (out / "README.md").read_text()
    assert "uint8 `(N, 4, 128, 128)`" in card and "`controls`: float32 `(N, 3)`" in card
    assert "| laps completed (share of episodes) | 1.00 |" in card  # the shipped eval.json


def test_a_q_network_export_ships_its_action_table(tmp_path: Path) -> None:
    path = export_model("pretrained/d3qn-scratch", tmp_path, "torchscript")
    assert path.name == "policy.pt"
    with open(tmp_path / "action_table.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 13 * 9 * 9
    # the card's formula, by hand: index = (i_steer·9 + i_accel)·9 + i_brake
    assert {k: float(v) for k, v in rows[0].items()} == {"index": 0, "steer": -1, "accel": 0,
                                                          "brake": 0}
    i = (12 * 9 + 8) * 9 + 0  # full right, full throttle, no brake
    assert [float(rows[i][k]) for k in ("steer", "accel", "brake")] == [1.0, 1.0, 0.0]
    assert "index = (i_steer · 9 + i_accel) · 9 + i_brake" in (tmp_path / "README.md").read_text()


def test_an_unknown_format_is_refused_by_the_cli(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit):
        main(["export", "pretrained", "--out", str(tmp_path), "--format", "tflite"])
    assert "invalid choice: 'tflite'" in capsys.readouterr().err
