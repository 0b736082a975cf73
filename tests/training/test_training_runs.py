"""The run folder, resuming, and stopping: by budget, by SIGTERM, and by `kill -9`."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from training_testlib import EPISODE_STEPS, make_config

from pixeldrive.agents import make_agent
from pixeldrive.checkpoint import load_modules, load_optimizers, read_meta, resolve_checkpoint
from pixeldrive.config import validate_config
from pixeldrive.train import Trainer, load_run_config

HERE = Path(__file__).resolve().parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def jsonl(path: Path) -> list[dict]:
    text = path.read_text()
    assert text == "" or text.endswith("\n"), f"{path.name} ends in a torn line"
    return [json.loads(line) for line in text.splitlines()]


def optimizer_steps(opt: torch.optim.Optimizer) -> set[int]:
    return {int(s["step"]) for s in opt.state.values()}


def weights(agent) -> dict[str, torch.Tensor]:
    return {f"{n}.{k}": v.clone() for n, m in agent.modules().items()
            for k, v in m.state_dict().items()}


def load_every_checkpoint(run_dir: Path) -> list[Path]:
    """Load every complete checkpoint of a run into a fresh agent; returns them by step."""
    ckpts = sorted(p for p in (run_dir / "checkpoints").iterdir()
                   if p.is_dir() and not p.name.startswith("."))
    for ckpt in ckpts:
        meta = read_meta(ckpt)
        cfg = validate_config(meta["config"])
        agent = make_agent(cfg, tuple(meta["obs_shape"]), meta["n_actions"], "cpu",
                           np.random.default_rng(0))
        load_modules(ckpt, agent.modules(), meta)
        load_optimizers(ckpt, agent.optimizers(), meta)
        assert ckpt.name == f"step-{meta['counters']['steps']:09d}"
    return ckpts


def test_a_short_run_writes_its_folder(run_dir: Path) -> None:
    cfg = make_config("dqn", total_steps=200, start_training_at=40, eval_interval=100,
                      snapshot_interval=4, evaluation_samples=1)
    rows: list[dict] = []
    result = Trainer(cfg, run_dir, progress=rows.append).train()
    assert result["stop_reason"] == "total_steps" and result["steps"] == 200
    # the progress callback hears of each episode, and of each evaluation episode as it ends
    assert sum(r["kind"] == "episode" for r in rows) == 200 // EPISODE_STEPS
    assert [(r["steps"], r["done"], r["total"]) for r in rows if r["kind"] == "evaluating"] \
        == [(100, 1, 1), (200, 1, 1)]

    assert load_run_config(run_dir) == cfg
    episodes = jsonl(run_dir / "episodes.jsonl")
    assert [e["episode"] for e in episodes] == list(range(200 // EPISODE_STEPS))
    assert [e["steps"] for e in episodes] == [EPISODE_STEPS * (i + 1) for i in range(10)]
    assert all(e["episode_steps"] == EPISODE_STEPS for e in episodes)
    assert all(-EPISODE_STEPS <= e["return"] <= EPISODE_STEPS for e in episodes)
    evals = jsonl(run_dir / "evals.jsonl")
    assert [e["steps"] for e in evals] == [100, 200]
    assert all(len(e["per_episode"]) == 1 for e in evals)
    # the clock: training seconds before each evaluation leave the evaluations out
    assert [e["updates"] for e in evals] == [100 - 40 + 1, 200 - 40 + 1]
    assert all(e["eval_seconds"] > 0 for e in evals)
    assert 0 < evals[0]["train_time"] < evals[1]["train_time"]
    assert result["eval_time"] == pytest.approx(sum(e["eval_seconds"] for e in evals))
    assert evals[1]["train_time"] + result["eval_time"] <= result["wall_time"]

    # snapshots every 4 episodes (steps 80, 160), the first evaluation's (the best so far)
    # and the final one; `best` names the better evaluation's
    names = [p.name for p in load_every_checkpoint(run_dir)]
    assert names == ["step-000000080", "step-000000100", "step-000000160", "step-000000200"]
    score = [(e["lap_completion_rate"], e["mean_speed"] if e["lap_completion_rate"] else 0.0,
              e["mean_return"]) for e in evals]
    best = 200 if score[1] > score[0] else 100
    assert resolve_checkpoint(run_dir / "best").name == f"step-{best:09d}"
    assert (run_dir / "checkpoints" / "latest").read_text().strip() == "step-000000200"
    assert resolve_checkpoint(run_dir).name == "step-000000200"

    report = json.loads((run_dir / "report.json").read_text())
    assert report["episodes"] == 10 and report["steps"] == 200
    assert report["final_eval"]["steps"] == 200
    assert (run_dir / "report.png").read_bytes()[:8] == PNG_MAGIC


def test_a_folder_that_holds_a_run_is_refused(run_dir: Path) -> None:
    cfg = make_config("dqn", total_steps=40, start_training_at=20, evaluation_samples=0)
    Trainer(cfg, run_dir).train()
    before = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    with pytest.raises(FileExistsError, match="already holds a run"):
        Trainer(cfg, run_dir)
    after = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    assert after == before


@pytest.mark.timeout(240)
@pytest.mark.parametrize("algorithm", ["dqn", "td3"])
def test_resume_continues_every_counter(algorithm: str, run_dir: Path) -> None:
    first_budget, second_budget, start = 300, 600, 50
    cfg = make_config(algorithm, total_steps=first_budget, start_training_at=start,
                      eval_interval=100, snapshot_interval=5, evaluation_samples=1,
                      **{"strategy.epsilon_decay": 1.0 / 400})
    first = Trainer(cfg, run_dir)
    r1 = first.train()
    updates1 = first_budget - start + 1
    assert (r1["steps"], r1["episodes"], r1["updates"]) == (first_budget, 15, updates1)
    opt_steps1 = {n: optimizer_steps(o) for n, o in first.agent.optimizers().items()}
    if algorithm == "dqn":
        assert opt_steps1 == {"q": {updates1}}
        assert first.agent.exploration_value == pytest.approx(1.0 - first_budget / 400)
    else:
        assert opt_steps1 == {"critic": {updates1}, "actor": {updates1 // 2}}

    resumed_cfg = load_run_config(run_dir).model_copy(update={"total_steps": second_budget})
    second = Trainer(resumed_cfg, run_dir, resume=True)
    assert load_run_config(run_dir).total_steps == second_budget  # the new budget sticks
    c = second.counters
    assert (c.steps, c.episodes, c.updates) == (first_budget, 15, updates1)
    assert second.agent.updates == first.agent.updates == updates1
    assert second.agent.exploration_value == first.agent.exploration_value
    assert second.agent.exploration_state() == first.agent.exploration_state()
    assert {n: optimizer_steps(o) for n, o in second.agent.optimizers().items()} == opt_steps1
    w1, w2 = weights(first.agent), weights(second.agent)
    assert w1.keys() == w2.keys() and all(torch.equal(w1[k], w2[k]) for k in w1)

    r2 = second.train()
    # updates restart `start_training_at` steps after the resume, while the memory refills
    updates2 = updates1 + second_budget - (first_budget + start) + 1
    assert (r2["steps"], r2["episodes"], r2["updates"]) == (second_budget, 30, updates2)
    assert r2["wall_time"] > r1["wall_time"]
    if algorithm == "dqn":
        assert {n: optimizer_steps(o) for n, o in second.agent.optimizers().items()} \
            == {"q": {updates2}}
        assert second.agent.explorer.schedule.t == second_budget
    else:
        assert second.agent.updates == updates2
        assert optimizer_steps(second.agent.optimizers()["actor"]) == {updates2 // 2}

    episodes = jsonl(run_dir / "episodes.jsonl")
    assert [e["episode"] for e in episodes] == list(range(30))
    assert [e["steps"] for e in episodes] == [EPISODE_STEPS * (i + 1) for i in range(30)]
    ups = [e["updates"] for e in episodes]
    assert ups == sorted(ups) and ups[14] == updates1 and ups[-1] == updates2
    exploration = [e["exploration"] for e in episodes]
    assert exploration == sorted(exploration, reverse=True)  # never jumps back up
    if algorithm == "dqn":
        assert exploration[15] == pytest.approx(max(0.05, 1.0 - 320 / 400))
    evals = jsonl(run_dir / "evals.jsonl")
    assert [e["steps"] for e in evals] == [100, 200, 300, 400, 500, 600]
    report = json.loads((run_dir / "report.json").read_text())
    assert report["episodes"] == 30 and report["steps"] == second_budget


SCRIPT = textwrap.dedent("""
    import json, sys
    import torch
    sys.path.insert(0, {here!r})
    torch.set_num_threads(1)
    from training_testlib import make_config
    from pixeldrive.train import Trainer
    cfg = make_config("dqn", total_steps=10**7, start_training_at=40, eval_interval=0,
                      evaluation_samples=1, snapshot_interval=int(sys.argv[2]))
    result = Trainer(cfg, sys.argv[1]).train()
    print("RESULT " + json.dumps(result))
""")


def start_training(tmp_path: Path, run_dir: Path, snapshot_interval: int) -> subprocess.Popen:
    script = tmp_path / "train_forever.py"
    script.write_text(SCRIPT.format(here=str(HERE)))
    return subprocess.Popen([sys.executable, str(script), str(run_dir), str(snapshot_interval)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)


def wait_for(proc: subprocess.Popen, ready, what: str, timeout: float = 180.0) -> None:
    deadline = time.monotonic() + timeout
    while not ready():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"training exited early ({proc.returncode}) waiting for {what}:\n{err}")
        if time.monotonic() > deadline:
            proc.kill()
            proc.communicate()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def episode_lines(run_dir: Path) -> int:
    path = run_dir / "episodes.jsonl"
    return path.read_text().count("\n") if path.exists() else 0


@pytest.mark.timeout(300)
def test_sigterm_stops_with_a_final_checkpoint_and_report(tmp_path: Path, run_dir: Path) -> None:
    proc = start_training(tmp_path, run_dir, snapshot_interval=10**6)
    wait_for(proc, lambda: episode_lines(run_dir) >= 3, "three episodes")
    assert not (run_dir / "checkpoints").exists()  # no snapshot before the stop
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    result = json.loads(out.split("RESULT ", 1)[1])
    assert result["stop_reason"] == "SIGTERM"

    ckpt = resolve_checkpoint(run_dir)
    meta = read_meta(ckpt)
    assert meta["counters"]["steps"] == result["steps"] >= 3 * EPISODE_STEPS
    assert meta["counters"]["episodes"] == result["episodes"] == episode_lines(run_dir)
    assert meta["counters"]["updates"] == result["updates"] > 0
    load_every_checkpoint(run_dir)
    report = json.loads((run_dir / "report.json").read_text())
    assert report["episodes"] == result["episodes"]
    assert (run_dir / "report.png").read_bytes()[:8] == PNG_MAGIC

    # and the stopped run resumes where it stopped
    cfg = load_run_config(run_dir).model_copy(update={"total_steps": result["steps"] + 40})
    trainer = Trainer(cfg, run_dir, resume=True)
    assert trainer.counters.steps == result["steps"]
    assert trainer.train()["steps"] == result["steps"] + 40


@pytest.mark.timeout(300)
def test_kill_9_leaves_a_resumable_run(tmp_path: Path, run_dir: Path) -> None:
    proc = start_training(tmp_path, run_dir, snapshot_interval=1)
    ckpt_dir = run_dir / "checkpoints"

    def snapshots() -> int:
        if not ckpt_dir.exists():
            return 0
        return sum(1 for p in ckpt_dir.iterdir() if p.name.startswith("step-"))

    wait_for(proc, lambda: snapshots() >= 4, "four snapshots")
    time.sleep(0.37)  # somewhere inside an episode, or a snapshot being written
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL

    ckpts = load_every_checkpoint(run_dir)
    latest = resolve_checkpoint(run_dir)
    assert not latest.name.startswith(".") and latest in ckpts
    saved = read_meta(latest)["counters"]
    # a torn last line, as a kill in the middle of a write leaves it
    with open(run_dir / "episodes.jsonl", "a") as f:
        f.write('{"episode": 9999, "ret')

    cfg = load_run_config(run_dir).model_copy(update={"total_steps": saved["steps"] + 60})
    trainer = Trainer(cfg, run_dir, resume=True)
    assert trainer.counters.steps == saved["steps"]
    assert trainer.counters.episodes == saved["episodes"]
    result = trainer.train()
    assert result["steps"] == saved["steps"] + 60

    episodes = jsonl(run_dir / "episodes.jsonl")
    assert [e["episode"] for e in episodes] == list(range(result["episodes"]))
    steps = [e["steps"] for e in episodes]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)
    jsonl(run_dir / "evals.jsonl")
    load_every_checkpoint(run_dir)
    report = json.loads((run_dir / "report.json").read_text())
    assert report["episodes"] == result["episodes"]
    assert resolve_checkpoint(run_dir).name == f"step-{result['steps']:09d}"


def _record_learning_rates(trainer: Trainer) -> list[tuple[int, float, float]]:
    """(env step, actor lr, critic lr) at every update the trainer makes."""
    seen: list[tuple[int, float, float]] = []
    agent, update = trainer.agent, trainer.agent.update

    def recording(batch):
        seen.append((trainer.counters.steps, agent.actor_optimizer.param_groups[0]["lr"],
                     agent.critic_optimizer.param_groups[0]["lr"]))
        return update(batch)

    agent.update = recording
    return seen


def test_final_learning_rate_decays_linearly_to_the_last_step_and_across_a_resume(
        run_dir: Path) -> None:
    cfg = make_config("td3", total_steps=60, start_training_at=20, evaluation_samples=0,
                      **{"actor_optimizer.final_learning_rate": 1e-4})
    trainer = Trainer(cfg, run_dir)
    seen = _record_learning_rates(trainer)
    trainer.train()
    assert len(seen) > 20
    for steps, actor_lr, critic_lr in seen:
        assert actor_lr == pytest.approx(1e-3 - 9e-4 * (steps - 20) / 40)
        assert critic_lr == 1e-3  # no final_learning_rate: constant
    assert seen[-1][0] == 60 and seen[-1][1] == pytest.approx(1e-4)

    # a larger budget at resume stretches the decay: the rate at step s is the new budget's
    trainer = Trainer(load_run_config(run_dir).model_copy(update={"total_steps": 100}), run_dir,
                      resume=True)
    seen = _record_learning_rates(trainer)
    trainer.train()
    assert seen and seen[0][0] > 60
    for steps, actor_lr, _ in seen:
        assert actor_lr == pytest.approx(1e-3 - 9e-4 * (steps - 20) / 80)
    assert seen[-1][1] == pytest.approx(1e-4)


def test_decay_steps_ends_the_decay_early_and_holds_the_final_rate(run_dir: Path) -> None:
    cfg = make_config("td3", total_steps=60, start_training_at=20, evaluation_samples=0,
                      **{"critic_optimizer.final_learning_rate": 1e-4,
                         "critic_optimizer.decay_steps": 40})
    trainer = Trainer(cfg, run_dir)
    seen = _record_learning_rates(trainer)
    trainer.train()
    assert any(s > 40 for s, _, _ in seen) and any(s < 40 for s, _, _ in seen)
    for steps, actor_lr, critic_lr in seen:
        assert critic_lr == pytest.approx(1e-3 - 9e-4 * min(steps - 20, 20) / 20)
        assert actor_lr == 1e-3


def test_decay_steps_needs_a_decay_that_begins_before_it() -> None:
    with pytest.raises(ValueError, match="critic_optimizer.decay_steps.*final_learning_rate"):
        make_config("td3", **{"critic_optimizer.decay_steps": 50000})
    with pytest.raises(ValueError, match="actor_optimizer.decay_steps.*start_training_at"):
        make_config("td3", start_training_at=5000, **{"actor_optimizer.final_learning_rate": 3e-5,
                                                      "actor_optimizer.decay_steps": 5000})


def test_final_learning_rate_is_checked_like_learning_rate() -> None:
    with pytest.raises(ValueError, match="final_learning_rate"):
        make_config("dqn", **{"optimizer.final_learning_rate": 0.0})
    cfg = make_config("dqn", **{"optimizer.final_learning_rate": 1e-5})
    assert cfg.optimizers()["q"].final_learning_rate == 1e-5
