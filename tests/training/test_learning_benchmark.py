"""benchmarks/learning.py at a tiny budget: our DQN and SB3's on the oval, curves in the JSON,
and a rerun with the same --keep folder that skips what is finished."""

from __future__ import annotations

import importlib.util
import json
import math
import re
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
    # between evaluations our entry says where it is, on stderr (here: a log, not a terminal)
    err = capsys.readouterr().err
    assert re.search(r"^dqn seed 0 [\d,]+ / 300 steps \(", err, re.M), err

    result = json.loads(out.read_text())
    assert result["machine"]["cpus"] and result["machine"]["torch"]
    assert result["machine"]["cpu_model"] and isinstance(result["machine"]["native_bf16"], bool)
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


@pytest.mark.timeout(300)
def test_pick_tracks_choose_the_best_checkpoint_and_held_out_figures_report_it(
        tmp_path: Path, capsys) -> None:
    bench = load_script()
    keep, out = tmp_path / "runs", tmp_path / "learning.json"
    argv = ["--entries", "dqn,sb3-dqn", "--steps", "200", "--eval-interval", "100",
            "--eval-episodes", "1", "--train-tracks", "oval", "--eval-tracks", "oval",
            "--pick-tracks", "circle", "--threads", "1", "--keep", str(keep), "--out", str(out),
            "--plot", str(tmp_path / "learning.png")]
    for item in ("network.width=0.25", "network.features=64", "replay_memory.memory_size=1000",
                 "start_training_at=50", "num_max_steps=60", "strategy.random_brake=0.1"):
        argv += ["--set", item]
    for item in ("buffer_size=1000", "learning_starts=50"):
        argv += ["--sb3-set", item]
    with pytest.raises(SystemExit, match="shares"):
        bench.main([*argv, "--pick-tracks", "oval,circle"])
    assert bench.main(argv) == 0
    printed = capsys.readouterr().out
    assert "pick tracks: laps" in printed

    result = json.loads(out.read_text())
    assert result["settings"]["pick_tracks"] == "circle"
    for name in ("dqn", "sb3-dqn"):
        run = result["entries"][name]["seeds"]["0"]
        assert [r["steps"] for r in run["curve"]] == [100, 200], name
        for row in run["curve"]:
            assert math.isfinite(row["pick_mean_return"]), name
            assert 0.0 <= row["pick_lap_completion_rate"] <= 1.0, name
        assert all(r["pick_mean_speed"] >= 0.0 for r in run["curve"]), name
        scores = [(r["pick_lap_completion_rate"],
                   r["pick_mean_speed"] if r["pick_lap_completion_rate"] > 0 else 0.0,
                   r["pick_mean_return"]) for r in run["curve"]]
        chosen = run["curve"][scores.index(max(scores))]
        assert run["summary"]["picked_steps"] == chosen["steps"], name
        assert run["summary"]["picked_mean_progress"] == chosen["mean_progress"], name

    # ours: evals.jsonl holds the held-out evaluations, picks.jsonl the pick ones, and
    # `best` is the checkpoint of the best pick evaluation
    from pixeldrive.checkpoint import read_meta, resolve_checkpoint
    from pixeldrive.fileio import read_jsonl

    run_dir = keep / "dqn" / "seed0"
    evals, picks = read_jsonl(run_dir / "evals.jsonl"), read_jsonl(run_dir / "picks.jsonl")
    assert [e["steps"] for e in evals] == [e["steps"] for e in picks] == [100, 200]
    assert {e["per_episode"][0]["track_seed"] for e in evals} != \
        {p["per_episode"][0]["track_seed"] for p in picks}
    curve = result["entries"]["dqn"]["seeds"]["0"]["curve"]
    assert [r["mean_return"] for r in curve] == [e["mean_return"] for e in evals]
    assert [r["pick_mean_return"] for r in curve] == [p["mean_return"] for p in picks]
    best = read_meta(resolve_checkpoint(run_dir / "best"))
    assert best["counters"]["steps"] == result["entries"]["dqn"]["seeds"]["0"]["summary"][
        "picked_steps"]
    assert best["counters"]["best_eval"] == list(max(
        (p["lap_completion_rate"], p["mean_speed"] if p["lap_completion_rate"] > 0 else 0.0,
         p["mean_return"]) for p in picks))


def test_the_pick_ranks_equal_laps_by_speed_and_points_without_a_pick_speed_by_return() -> None:
    load_script()  # puts benchmarks/ on the path
    from learning_report import picked

    def point(steps: int, laps: float, ret: float, speed: float | None = None) -> dict:
        row = {"steps": steps, "lap_completion_rate": laps, "mean_progress": laps,
               "speed_vs_expert": 0.8, "pick_lap_completion_rate": laps, "pick_mean_return": ret}
        return row if speed is None else {**row, "pick_mean_speed": speed}

    # a full lap's return barely depends on pace: the faster of two that lap alike is picked
    assert picked([point(10, 1.0, 1900.0, 15.0), point(20, 1.0, 1850.0, 17.0),
                   point(30, 0.9, 2000.0, 20.0)])["picked_steps"] == 20
    # without a lap, speed is not a merit: the return decides
    assert picked([point(10, 0.0, 50.0, 30.0), point(20, 0.0, 60.0, 5.0)])["picked_steps"] == 20
    # points recorded before the pick's speed was rank as their runs did, by return
    assert picked([point(10, 1.0, 1900.0), point(20, 1.0, 1850.0)])["picked_steps"] == 10
    assert picked([point(10, 1.0, 1900.0, 15.0), point(20, 1.0, 1900.0, 15.0)])[
        "picked_steps"] == 10  # the first of equals, as the Trainer keeps it


def test_the_host_block_names_the_cpu_and_falls_back_without_cpuinfo(monkeypatch) -> None:
    load_script()  # puts benchmarks/ on the path
    import host

    block = host.host("cpu")
    assert block["cpu_model"] and isinstance(block["native_bf16"], bool)
    assert block["commit"] is None or len(block["commit"]) == 40
    assert block["load_average_1min_at_start"] >= 0.0

    def no_cpuinfo(self: Path) -> str:
        raise PermissionError(self)

    monkeypatch.setattr(Path, "read_text", no_cpuinfo)
    monkeypatch.setattr(host.platform, "processor", lambda: "")
    monkeypatch.setattr(host.platform, "machine", lambda: "aarch64")
    assert host.cpu_model() == "aarch64"


@pytest.mark.timeout(300)
def test_the_honest_mode_trains_seeds_tests_them_and_resumes(tmp_path: Path, capsys) -> None:
    bench = load_script()
    keep, out = tmp_path / "sweep", tmp_path / "results"
    argv = ["--preset", "dqn", "--seeds", "0-1", "--steps", "40", "--eval-interval", "40",
            "--eval-episodes", "1", "--train-tracks", "oval", "--eval-tracks", "oval",
            "--threads", "1", "--keep", str(keep), "--test-out", str(out),
            "--test-per-group", "1"]
    for item in ("network.width=0.25", "network.features=64", "replay_memory.memory_size=100",
                 "start_training_at=20", "num_max_steps=12", "env.size=56"):
        argv += ["--set", item]
    assert bench.main(argv) == 0
    result = json.loads((out / "learning-test-dqn.json").read_text())
    assert set(result["seeds"]) == {"seed0", "seed1"}
    for run in result["seeds"].values():
        assert [(r["group"], r["track_seed"]) for r in run["per_episode"]] == \
            [("normal", 7000), ("mirrored", "m7020"), ("hard", 7040)]
        assert run["checkpoint"].endswith("step-000000040")  # `best`, chosen on the oval
    agg = result["aggregate"]
    assert agg["seeds"] == 2 and agg["laps"]["worst_seed"] in ("seed0", "seed1")
    lo, hi = agg["laps"]["ci95"]
    assert 0.0 <= lo <= agg["laps"]["iqm"] <= hi <= 1.0
    assert set(agg["laps"]["by_group"]) == {"normal", "mirrored", "hard"}
    # twelve steps never make a lap: every track is a failure, with its pictures and trace
    page = (out / "learning-test-dqn" / "failures.md").read_text()
    assert "6 failed tracks." in page
    for run in result["seeds"].values():
        assert len(run["failures"]) == 3
    for link in re.findall(r"\]\(([^)]+)\)", page):
        assert (out / "learning-test-dqn" / link).is_file(), link
    capsys.readouterr()

    assert bench.main(argv) == 0  # a rerun trains nothing and drives nothing again
    said = capsys.readouterr().out
    assert said.count("skipped") == 2 and said.count("reused") == 2, said
