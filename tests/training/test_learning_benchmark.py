"""benchmarks/learning.py at a tiny budget: our DQN and SB3's on the oval, curves in the JSON,
and a rerun with the same --keep folder that skips what is finished."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "learning.py"
FIGURES = ("train_wall_s", "updates", "lap_completion_rate", "mean_progress", "mean_speed",
           "off_track_rate", "mean_return", "speed_vs_expert")


def load_script():
    spec = importlib.util.spec_from_file_location("learning_benchmark", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.timeout(300)
def test_tiny_budget_records_curves_and_resumes(tmp_path: Path, capsys) -> None:
    bench = load_script()
    keep, out = tmp_path / "runs", tmp_path / "learning.json"
    argv = ["--entries", "dqn,sb3-dqn", "--steps", "300", "--eval-interval", "300",
            "--eval-episodes", "1", "--train-tracks", "oval", "--eval-tracks", "oval",
            "--threads", "1", "--keep", str(keep), "--out", str(out),
            "--plot", str(tmp_path / "learning.png")]
    for item in ("network.width=0.25", "network.features=64", "replay_memory.memory_size=1000",
                 "start_training_at=100", "num_max_steps=100",
                 "strategy.random_brake=0.1"):  # SB3's DQN explores through the wrapped space
        argv += ["--set", item]
    for item in ("buffer_size=1000", "learning_starts=100"):
        argv += ["--sb3-set", item]
    assert bench.main(argv) == 0

    result = json.loads(out.read_text())
    assert result["machine"]["cpus"] and result["machine"]["torch"]
    assert "--steps 300" in result["command"]
    assert set(result["entries"]) == {"dqn", "sb3-dqn"}
    for name, entry in result["entries"].items():
        run = entry["seeds"]["0"]
        assert run["status"] == "finished", name
        assert [r["steps"] for r in run["curve"]] == [300], name
        row = run["curve"][0]
        for key in FIGURES:
            assert isinstance(row[key], int | float) and math.isfinite(row[key]), (name, key)
        assert 0 < row["updates"] <= 300 // 4 + 1 and row["train_wall_s"] > 0
        assert run["summary"]["env_steps"] == 300 and run["summary"]["updates_per_s"] > 0
    assert result["entries"]["sb3-dqn"]["sb3_kwargs"]["buffer_size"] == 1000
    assert (tmp_path / "learning.png").stat().st_size > 0
    assert (keep / "dqn" / "seed0" / "checkpoints" / "step-000000300").exists()
    capsys.readouterr()

    # the same command again: both finished, nothing trains, the curves come back unchanged
    kept = [keep / "dqn" / "seed0" / "checkpoints" / "latest",
            keep / "sb3-dqn" / "seed0" / "model.zip",
            *(keep / n / "seed0" / "evals.jsonl" for n in ("dqn", "sb3-dqn"))]
    before = [(p.stat().st_mtime_ns, p.read_bytes()) for p in kept]
    assert bench.main(argv) == 0
    printed = capsys.readouterr().out
    assert "dqn seed 0: finished at 300 env steps, skipped" in printed
    assert "sb3-dqn seed 0: finished at 300 env steps, skipped" in printed
    assert [(p.stat().st_mtime_ns, p.read_bytes()) for p in kept] == before
    again = json.loads(out.read_text())
    for name in ("dqn", "sb3-dqn"):
        assert again["entries"][name]["seeds"]["0"]["curve"] == \
            result["entries"][name]["seeds"]["0"]["curve"]

    # a larger budget resumes both from where they stopped, keeping the earlier evaluation
    assert bench.main([*argv, "--steps", "400"]) == 0
    grown = json.loads(out.read_text())
    for name in ("dqn", "sb3-dqn"):
        curve = grown["entries"][name]["seeds"]["0"]["curve"]
        assert [r["steps"] for r in curve] == [300, 400], name
        assert curve[0] == result["entries"][name]["seeds"]["0"]["curve"][0], name
        assert curve[1]["train_wall_s"] > curve[0]["train_wall_s"], name
        assert curve[1]["updates"] >= curve[0]["updates"], name


def test_sb3_action_noise_takes_one_sigma_or_one_per_control() -> None:
    bench = load_script()
    assert list(bench.sb3_action_noise(0.1)._sigma) == [0.1, 0.1, 0.1]
    assert list(bench.sb3_action_noise([0.6, 0.6, 0.1])._sigma) == [0.6, 0.6, 0.1]
    for bad in ([0.6, 0.1], -0.1):
        with pytest.raises(SystemExit, match="action_noise_sigma"):
            bench.sb3_action_noise(bad)
