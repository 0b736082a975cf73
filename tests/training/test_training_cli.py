"""`pixeldrive train | eval | report` in-process, on the bar-side task and on the real sim."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from training_testlib import SOURCE, tiny_config

from pixeldrive.checkpoint import resolve_checkpoint
from pixeldrive.cli import main
from pixeldrive.envs.factory import make_env
from pixeldrive.saved import load_agent
from pixeldrive.train import load_run_config

EVAL_KEYS = ("episodes", "mean_return", "mean_progress", "lap_completion_rate", "mean_speed",
             "off_track_rate")


def _no_nan(name: str):
    raise ValueError(f"{name} is not JSON")


def one_json_object(out: str, strict: bool) -> dict:
    lines = [line for line in out.splitlines() if line.strip()]
    assert len(lines) == 1, out
    obj = json.loads(lines[0], parse_constant=_no_nan) if strict else json.loads(lines[0])
    assert isinstance(obj, dict)
    for key in EVAL_KEYS:
        assert isinstance(obj[key], int | float) and math.isfinite(obj[key]), (key, obj[key])
    return obj


@pytest.fixture
def config_file(tmp_path: Path) -> Path:
    path = tmp_path / "bar.yaml"
    path.write_text(yaml.safe_dump(tiny_config("d3qn", start_training_at=40,
                                               evaluation_samples=1)))
    return path


@pytest.mark.timeout(240)
def test_train_eval_report_on_a_gym_source(tmp_path: Path, config_file: Path, capsys,
                                           monkeypatch) -> None:
    run = tmp_path / "run"
    assert main(["train", "--config", str(config_file), "--run-dir", str(run), "--steps", "120",
                 "--set", "replay_memory.memory_size=500", "--seed", "3"]) == 0
    cfg = load_run_config(run)
    assert (cfg.total_steps, cfg.replay_memory.memory_size, cfg.seed) == (120, 500, 3)
    assert cfg.env.source == SOURCE and cfg.algorithm == "d3qn"
    assert (run / "checkpoints" / "step-000000120" / "meta.json").exists()
    capsys.readouterr()

    # a second train into the same folder refuses; --resume continues it with a new budget
    assert main(["train", "--config", str(config_file), "--run-dir", str(run)]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert main(["train", "--resume", str(run), "--set", "seed=4"]) == 2
    assert main(["train", "--resume", str(run), "--seed", "4", "--source", "sim"]) == 2
    assert "drop --seed, --source (only --steps, --device and --workers may change)" in capsys.readouterr().err
    assert main(["train", "--resume", str(run), "--steps", "-5"]) == 2
    assert "config.yaml with the override total_steps=-5: field `total_steps`" in capsys.readouterr().err
    assert main(["train", "--resume", str(run), "--steps", "160"]) == 0
    episodes = [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]
    assert [e["episode"] for e in episodes] == list(range(8))
    assert (run / "checkpoints" / "step-000000160").exists()
    capsys.readouterr()

    assert main(["eval", "--checkpoint", str(run), "--json", "--episodes", "3"]) == 0
    out, err = capsys.readouterr()
    result = one_json_object(out, strict=False)
    assert result["episodes"] == 3 and len(result["per_episode"]) == 3
    # progress goes to stderr, a line per episode, and leaves stdout to the JSON
    shown = [line for line in err.splitlines() if line.startswith("episode ")]
    assert [line.split(":")[0] for line in shown] == [f"episode {k}/3" for k in (1, 2, 3)]
    assert f"return {result['per_episode'][2]['return']:.1f}" in shown[2]
    assert result["checkpoint"].endswith("step-000000160")
    # the run's best evaluation, on two threads (the tests run on one)
    threads = torch.get_num_threads()
    try:
        assert main(["eval", "--checkpoint", str(run / "best"), "--json", "--episodes", "1",
                     "--threads", "2"]) == 0
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(threads)
    best = one_json_object(capsys.readouterr().out, strict=False)
    assert best["checkpoint"] == str(resolve_checkpoint(run / "best"))
    with pytest.raises(SystemExit):
        main(["eval", "--checkpoint", str(run), "--threads", "0"])
    assert "--threads" in capsys.readouterr().err
    # the same greedy episodes, driven here from the loaded checkpoint, score the same
    cfg, agent, _ = load_agent(str(run))
    env = make_env(cfg.env, True, cfg.num_max_steps, evaluation=True)
    returns = []
    for i in range(3):
        obs, _ = env.reset(seed=i)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(agent.act(obs, explore=False))
            total, done = total + r, term or trunc
        returns.append(total)
    assert result["mean_return"] == pytest.approx(np.mean(returns))
    assert [e["return"] for e in result["per_episode"]] == pytest.approx(returns)

    # Ctrl-C in the third episode: the two finished are summarized, nothing is written
    import pixeldrive.evaluate as evaluate_module

    real_evaluate = evaluate_module.evaluate

    def ctrl_c_in_the_third(*a, on_episode, **kw):
        def count(i: int, row: dict) -> None:
            on_episode(i, row)
            if i == 1:
                raise KeyboardInterrupt
        return real_evaluate(*a, on_episode=count, **kw)

    partial = tmp_path / "partial.json"
    with monkeypatch.context() as patch:
        patch.setattr(evaluate_module, "evaluate", ctrl_c_in_the_third)
        assert main(["eval", "--checkpoint", str(run), "--episodes", "3",
                     "--out", str(partial)]) == 130
    err = capsys.readouterr().err
    assert "episode 2/3:" in err and "episode 3/3" not in err
    assert "stopped after 2 of 3 episodes (nothing written): laps 0%" in err
    assert not partial.exists()

    for name in ("report.json", "report.png"):
        (run / name).unlink()
    assert main(["report", str(run)]) == 0
    report = json.loads((run / "report.json").read_text())
    assert report["episodes"] == 8 and report["steps"] == 160
    assert (run / "report.png").stat().st_size > 1000
    assert main(["report", str(tmp_path / "not-a-run")]) == 2
    capsys.readouterr()
    # zero episodes is a mistake in the sim, not a request for the default or for nothing
    assert main(["eval", "--checkpoint", str(run), "--episodes", "0"]) == 2
    assert "--episodes must be at least 1" in capsys.readouterr().err
    assert main(["play", "--checkpoint", str(run), "--episodes", "0"]) == 2
    assert "(0, until Ctrl-C, is for --source screen)" in capsys.readouterr().err


@pytest.mark.timeout(300)
def test_sim_smoke_run_end_to_end(tmp_path: Path, capsys) -> None:
    run = tmp_path / "sim-run"
    sets = {"env.track_seeds": "oval", "env.eval_track_seeds": "oval", "network.width": 0.25,
            "network.features": 64, "replay_memory.memory_size": 1000,
            "start_training_at": 100, "training_interval": 2, "num_max_steps": 100,
            "eval_interval": 0, "evaluation_samples": 1, "snapshot_interval": 2}
    argv = ["train", "--config", "dqn", "--source", "sim", "--run-dir", str(run),
            "--steps", "300"]
    for key, value in sets.items():
        argv += ["--set", f"{key}={value}"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    last = next(line for line in err.splitlines() if line.startswith("last eval:"))
    assert "x the expert's speed" in last, last  # on the sim the pace is measured
    assert "best eval:" in err and "--checkpoint" in err
    assert "pixel encoder in " in err  # the arithmetic the hours depend on
    cfg = load_run_config(run)
    assert cfg.env.source == "sim" and cfg.env.size == 128 and cfg.env.track_seeds == "oval"

    episodes = [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]
    assert episodes and all(e["track_seed"] == "oval" for e in episodes)
    assert all(e["episode_steps"] <= 100 and e["termination"] for e in episodes)
    assert all(0.0 <= e["progress"] < 5.0 for e in episodes)
    assert episodes[-1]["steps"] <= 300
    evals = [json.loads(line) for line in (run / "evals.jsonl").read_text().splitlines()]
    assert [e["steps"] for e in evals] == [300]
    assert evals[0]["per_episode"][0]["track_seed"] == "oval"
    report = json.loads((run / "report.json").read_text())
    assert report["episodes"] == len(episodes)
    capsys.readouterr()

    assert main(["eval", "--checkpoint", str(run), "--json", "--episodes", "1"]) == 0
    out, err = capsys.readouterr()
    result = one_json_object(out, strict=True)
    assert result["episodes"] == 1
    assert "episode 1/1: track oval  " in err and "x the expert's speed" in err
    assert 0.0 <= result["lap_completion_rate"] <= 1.0
    assert 0.0 <= result["off_track_rate"] <= 1.0
    assert result["mean_speed"] >= 0.0 and result["mean_progress"] >= 0.0
    assert math.isfinite(result["speed_vs_expert"])

    # the trained agent drives a recording; every stored control is its greedy choice
    from pixeldrive.data import Dataset
    from pixeldrive.saved import load_agent

    out = tmp_path / "agent-drives"
    threads = torch.get_num_threads()
    try:
        assert main(["record", "--controller", "agent", "--checkpoint", str(run), "--out",
                     str(out), "--track-seed", "oval", "--max-steps", "15", "--threads", "2"]) == 0
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(threads)
    _, agent, _ = load_agent(str(run))
    ep = next(Dataset(out).episodes())
    assert ep.steps == 15 and ep.action_index is not None
    for t in range(ep.steps):
        assert ep.action_index[t] == agent.act(ep.observation(t), explore=False)
    # DAgger corrections: the agent drives the same way, the expert's answers are stored
    fixed = tmp_path / "corrections"
    assert main(["record", "--controller", "agent", "--checkpoint", str(run), "--out", str(fixed),
                 "--track-seed", "oval", "--max-steps", "15", "--label", "expert"]) == 0
    lab = next(Dataset(fixed).episodes())
    assert np.array_equal(lab.frames, ep.frames)
    assert lab.meta["label"] == "expert"
    assert not np.array_equal(lab.action_index, ep.action_index)
    # a discrete agent can be disturbed too: the noise goes onto the continuous controls
    noisy = tmp_path / "noisy"
    assert main(["record", "--controller", "agent", "--checkpoint", str(run), "--out", str(noisy),
                 "--track-seed", "oval", "--max-steps", "15", "--disturb", "0.3"]) == 0
    shaken = next(Dataset(noisy).episodes())
    assert np.array_equal(shaken.action_index[0], ep.action_index[0])
    assert any(abs(shaken.info(t + 1)["executed_steer"] - shaken.actions[t, 0]) > 1e-3
               for t in range(shaken.steps))
    assert main(["record", "--controller", "agent", "--out", str(tmp_path / "x")]) == 2

    # the policy alone: smaller, and it acts exactly like the whole checkpoint
    shipped = tmp_path / "shipped"
    eval_json = tmp_path / "eval.json"
    assert main(["eval", "--checkpoint", str(run), "--episodes", "1", "--out",
                 str(eval_json)]) == 0
    assert json.loads(eval_json.read_text())["episodes"] == 1
    assert main(["export", str(run), "--out", str(shipped), "--eval", str(eval_json)]) == 0
    assert (shipped / "eval.json").exists()
    _, small, small_ckpt = load_agent(str(shipped))
    full_ckpt = load_agent(str(run))[2]
    assert (small_ckpt / "weights.safetensors").stat().st_size < \
        0.6 * (full_ckpt / "weights.safetensors").stat().st_size
    obs = np.stack([ep.observation(t) for t in range(ep.steps)])
    assert np.array_equal(small.greedy_actions(obs), agent.greedy_actions(obs))


def test_progress_off_a_terminal_is_a_line_a_minute_and_one_per_evaluation(capsys) -> None:
    from pixeldrive.cli.train import progress_printer

    now = [0.0]
    bar, show = progress_printer(live=False, every_s=60.0, clock=lambda: now[0])

    def tick(steps: int, ev: dict | None = None, updates: int = 10) -> None:
        show({"kind": "tick", "steps": steps, "total_steps": 10_000, "steps_per_s": 10.0,
              "exploration": 0.5, "last_eval": ev, "updates": updates})

    with bar:
        tick(250)  # the first tick is logged at once, without a time left: no pace yet
        now[0] = 30.0
        tick(500)  # within the minute: nothing
        show({"kind": "episode", "episode": 3, "return": 12.5, "mean100": 4.0,
              "exploration": 0.4, "last_eval": None, "steps": 520, "total_steps": 10_000})
        now[0] = 61.0
        tick(750)
        now[0] = 70.0
        ev = {"steps": 750, "mean_progress": 0.31, "lap_completion_rate": 0.1}
        tick(1000, ev)  # a new evaluation: logged at once
        now[0] = 80.0
        tick(1250, ev)  # the same evaluation again: not
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 3, lines
    assert lines[0].startswith("train 250 / 10,000 steps (2.5%) | 10 steps/s"), lines[0]
    assert lines[1].startswith("train 750 / 10,000 steps") and "ep 3 ret 12.5" in lines[1]
    assert "(7.5%), 19 min left" in lines[1]  # 500 steps in 61 s since the last line
    assert ", 5 min left" in lines[2]  # 250 steps in 9 s
    assert "eval progress 0.31 laps 10%" in lines[2] and lines[2].startswith("train 1,000 ")


def test_progress_off_a_terminal_gives_no_time_left_from_the_warm_up(capsys) -> None:
    from pixeldrive.cli.train import progress_printer

    now = [0.0]
    bar, show = progress_printer(live=False, every_s=60.0, clock=lambda: now[0])
    with bar:
        for t, steps, updates in ((0.0, 100, 0), (60.0, 6000, 0), (120.0, 6500, 125),
                                  (180.0, 7000, 250)):
            now[0] = t
            show({"kind": "tick", "steps": steps, "total_steps": 100_000, "steps_per_s": 50.0,
                  "exploration": 0.9, "last_eval": None, "updates": updates})
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 4 and not any("left" in line for line in lines[:3]), lines
    assert "(7.0%), 3.1 h left" in lines[3]  # 500 steps a minute, not the warm-up's 5,900


def test_the_live_bar_says_when_the_run_is_evaluating() -> None:
    from pixeldrive.cli.train import progress_printer

    bar, show = progress_printer(live=True)
    show({"kind": "tick", "steps": 500, "total_steps": 1000, "steps_per_s": 10.0,
          "exploration": 0.5, "last_eval": None, "updates": 10})
    assert bar.tasks[0].fields["status"].startswith("10 steps/s")
    show({"kind": "evaluating", "done": 3, "total": 20, "steps": 500, "total_steps": 1000})
    assert bar.tasks[0].fields["status"] == "evaluating: episode 3 of 20"
    assert bar.tasks[0].completed == 500
