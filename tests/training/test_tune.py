"""`pixeldrive tune`: the search space is checked before any trial, the objective's values,
and a study killed with SIGKILL mid-trial that resumes (shared by two processes)."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pixeldrive.config import ConfigError, load_config
from pixeldrive.tune import load_search_space, score

optuna = pytest.importorskip("optuna", reason="the tune extra: pip install 'pixeldrive[tune]'")

BASE = {  # CartPole with a tiny DQN: a trial is a second or two
    "algorithm": "dqn", "env": {"source": "gym:CartPole-v1"},
    "network": {"state_hidden": [16], "hidden": None},
    "num_episodes": 40, "num_max_steps": 100, "total_steps": 1500,
    "target_score": 25.0, "target_window": 4, "start_training_at": 32, "training_interval": 4,
    "target_update_interval": 20, "evaluation_samples": 0, "eval_interval": 0,
    "tensorboard": False, "num_threads": 1, "snapshot_interval": 1000,
    "replay_memory": {"memory_size": 1000, "sample_size": 32},
    "optimizer": {"learning_rate": 0.001},
    "strategy": {"epsilon_decay_method": "exponential", "epsilon_decay": 0.9,
                 "epsilon_decay_per_step": False, "min_epsilon": 0.05}}


def write_space(tmp_path: Path, trials: int = 4, **extra) -> Path:
    (tmp_path / "cartpole.yaml").write_text(yaml.safe_dump(BASE))
    space = {"preset": "cartpole.yaml", "objective": "episodes", "trials": trials,
             "params": {"optimizer.learning_rate": {"float": [0.0003, 0.003], "log": True},
                        "network.state_hidden": {"choice": [[16], [32, 16]]}},
             "report_every": 4, "heartbeat_s": 1, "grace_s": 2, **extra}
    path = tmp_path / "cartpole.tune.yaml"
    path.write_text(yaml.safe_dump(space))
    return path


def test_a_bad_search_space_names_the_field(tmp_path: Path) -> None:
    path = write_space(tmp_path, params={"discount_factor": {"float": [0.9, 1.5]}})
    with pytest.raises(ConfigError) as info:
        load_search_space(path)
    assert info.value.field == "params.discount_factor" and "1.5" in info.value.reason
    path = write_space(tmp_path, params={"discount_factor": {"float": [0.9, 0.99],
                                                             "choice": [0.9]}})
    with pytest.raises(ConfigError, match="exactly one"):
        load_search_space(path)


def test_the_objective_ranks_every_converged_run_before_any_other() -> None:
    cfg = load_config("seeds/lunar-ddpg")  # goal 200, 800 episodes, 1,000,000 steps
    done = {"converged": {"episodes": 124, "steps": 40_000}}
    assert score(done, cfg, "episodes", 210.0) == 124
    assert score(done, cfg, "steps", 210.0) == 40_000
    # not converged, best window mean 100: shortfall 100, 800 × (1 + 100/200) = 1200
    assert score({"converged": None}, cfg, "episodes", 100.0) == pytest.approx(1200.0)
    assert score({"converged": None}, cfg, "episodes", 250.0) == pytest.approx(800.0)


def trial_states(db: Path) -> list[str]:
    if not db.exists():
        return []
    try:
        with sqlite3.connect(db, timeout=5) as con:
            return [row[0] for row in con.execute("SELECT state FROM trials ORDER BY number")]
    except sqlite3.OperationalError:  # the tables are not there yet
        return []


def running_has_heartbeat(db: Path) -> bool:
    """Whether the RUNNING trial has written a heartbeat: only a trial with one can go stale
    (Optuna never fails a trial that died before its first heartbeat)."""
    try:
        with sqlite3.connect(db, timeout=5) as con:
            return con.execute("SELECT COUNT(*) FROM trials t JOIN trial_heartbeats h ON "
                               "h.trial_id = t.trial_id WHERE t.state = 'RUNNING'").fetchone()[0] > 0
    except sqlite3.OperationalError:
        return False


def tune(space: Path, run_dir: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.Popen([sys.executable, "-m", "pixeldrive", "tune", str(space),
                             "--run-dir", str(run_dir), "--json", "--plot"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def test_a_study_killed_mid_trial_resumes_shared_by_two_processes(tmp_path: Path) -> None:
    space, run_dir = write_space(tmp_path, trials=4), tmp_path / "study"
    db = run_dir / "study.db"
    first = tune(space, run_dir)
    deadline = time.monotonic() + 300  # seconds on a loaded machine; ~5 on an idle one
    while time.monotonic() < deadline and first.poll() is None:
        states = trial_states(db)
        if "COMPLETE" in states or "PRUNED" in states:
            if states[-1] == "RUNNING" and running_has_heartbeat(db):
                break
        time.sleep(0.05)
    assert first.poll() is None, first.communicate()
    first.send_signal(signal.SIGKILL)
    first.wait()
    assert trial_states(db)[-1] == "RUNNING"  # the killed trial, left behind
    time.sleep(2.5)  # past its heartbeat's grace: the next trial started fails it
    both = [tune(space, run_dir), tune(space, run_dir)]
    outs = [p.communicate(timeout=600) for p in both]
    assert all(p.returncode == 0 for p in both), outs
    states = trial_states(db)
    assert "FAIL" in states  # the killed one, failed and its parameters queued again
    assert states.count("COMPLETE") + states.count("PRUNED") >= 4
    summary = json.loads(outs[0][0].strip().splitlines()[-1])
    assert summary["finished"] >= 4 and summary["best"] is not None
    best = load_config(run_dir / "best.yaml")  # a whole config, loadable as a preset
    assert best.optimizer.learning_rate == pytest.approx(summary["best"]["params"][
        "optimizer.learning_rate"])
    assert (run_dir / "study.png").stat().st_size > 0
