"""An exported policy is the policy network alone: no optimizer file, no critic or target
weights; it loads for eval and play and acts exactly as the checkpoint it came from."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from safetensors import safe_open
from training_testlib import make_config

from pixeldrive.saved import export_policy, load_agent, resolve
from pixeldrive.train import Trainer

SHIPPED = ("pretrained", "pretrained/d3qn-scratch", "pretrained/td3-scratch")


def weight_modules(ckpt: Path) -> set[str]:
    with safe_open(str(ckpt / "weights.safetensors"), "pt") as f:
        return {key.split(".")[0] for key in f.keys()}


@pytest.mark.parametrize(("algorithm", "policy"), [("dqn", "online"), ("td3", "actor")])
def test_an_export_holds_the_policy_alone_and_acts_as_its_source(
        tmp_path: Path, algorithm: str, policy: str) -> None:
    run = tmp_path / "run"
    Trainer(make_config(algorithm, total_steps=40, start_training_at=20, evaluation_samples=0),
            run).train()
    _, full, source = load_agent(str(run))
    assert (source / "optim.safetensors").is_file()  # a training checkpoint keeps its state

    _, exported = export_policy(str(run), tmp_path / "shipped")
    assert exported == tmp_path / "shipped" / source.name
    assert sorted(p.name for p in exported.iterdir()) == ["meta.json", "weights.safetensors"]
    assert weight_modules(exported) == {policy}
    meta = json.loads((exported / "meta.json").read_text())
    assert meta["policy_only"] == policy and meta["optimizers"] == {}
    assert meta["exported_from"] == str(source)

    _, small, ckpt = load_agent(str(tmp_path / "shipped"))  # through `latest`
    assert ckpt == exported
    obs = np.random.default_rng(0).integers(0, 256, (16, *meta["obs_shape"]), dtype=np.uint8)
    assert np.array_equal(small.greedy_actions(obs), full.greedy_actions(obs))

    # exporting the export again changes nothing it holds and keeps naming the source
    _, again = export_policy(str(exported), tmp_path / "again")
    assert sorted(p.name for p in again.iterdir()) == ["meta.json", "weights.safetensors"]
    assert json.loads((again / "meta.json").read_text())["exported_from"] == str(source)
    assert (again / "weights.safetensors").read_bytes() == \
        (exported / "weights.safetensors").read_bytes()


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_agents_hold_their_policy_network_alone(name: str) -> None:
    ckpt = resolve(name)
    assert sorted(p.name for p in ckpt.iterdir()) == ["meta.json", "weights.safetensors"]
    meta = json.loads((ckpt / "meta.json").read_text())
    assert weight_modules(ckpt) == {meta["policy_only"]}
