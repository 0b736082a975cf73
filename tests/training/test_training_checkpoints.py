"""Checkpoints: an interrupted write never leaves one that would be picked; loading never
unpickles; weights that do not fit, or a damaged file, give a `CheckpointError` saying which."""

from __future__ import annotations

import json
import os
import pickle
import stat
import struct
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from training_testlib import make_config

import pixeldrive.checkpoint as checkpoint
from pixeldrive.agents import make_agent
from pixeldrive.checkpoint import (
    CheckpointError,
    load_modules,
    load_optimizers,
    read_meta,
    resolve_checkpoint,
)
from pixeldrive.config import validate_config
from pixeldrive.fileio import atomic_write_text
from pixeldrive.saved import load_agent
from pixeldrive.train import Trainer, load_run_config

CHECKPOINT_FILES = {"weights.safetensors", "optim.safetensors", "meta.json"}


def short_run(run_dir: Path, algorithm: str = "dqn", steps: int = 60, **overrides) -> Path:
    cfg = make_config(algorithm, total_steps=steps, start_training_at=20, evaluation_samples=0,
                      **overrides)
    Trainer(cfg, run_dir).train()
    return resolve_checkpoint(run_dir)


def resume(run_dir: Path, total_steps: int) -> Trainer:
    cfg = load_run_config(run_dir).model_copy(update={"total_steps": total_steps})
    return Trainer(cfg, run_dir, resume=True)


def fully_loads(ckpt: Path) -> None:
    meta = read_meta(ckpt)
    cfg = validate_config(meta["config"])
    agent = make_agent(cfg, tuple(meta["obs_shape"]), meta["n_actions"])
    load_modules(ckpt, agent.modules(), meta)
    load_optimizers(ckpt, agent.optimizers(), meta)


# -- interrupted writes -------------------------------------------------------------------

@pytest.mark.parametrize("failing_call", [1, 2], ids=["weights", "optimizer"])
def test_a_write_that_fails_midway_leaves_latest_on_the_previous_checkpoint(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch, failing_call: int) -> None:
    previous = short_run(run_dir)
    assert previous.name == "step-000000060"
    real_save = checkpoint.save_file
    calls = {"n": 0}

    def save_then_fail(tensors, filename, *args, **kwargs):
        calls["n"] += 1
        real_save(tensors, filename, *args, **kwargs)
        if calls["n"] == failing_call:
            path = Path(filename)
            data = path.read_bytes()
            path.write_bytes(data[: len(data) // 2])  # what a full disk or a crash leaves
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(checkpoint, "save_file", save_then_fail)
    trainer = resume(run_dir, 100)
    with pytest.raises(OSError, match="No space left"):
        trainer.train()
    assert calls["n"] == failing_call
    monkeypatch.undo()

    ckpt_dir = run_dir / "checkpoints"
    assert (ckpt_dir / "latest").read_text().strip() == previous.name
    assert resolve_checkpoint(run_dir) == previous
    assert not (ckpt_dir / "step-000000100").exists()
    for ckpt in ckpt_dir.iterdir():
        if ckpt.is_dir() and not ckpt.name.startswith("."):
            fully_loads(ckpt)
    # the next save, and a resume from the previous checkpoint, still work
    again = resume(run_dir, 100)
    assert again.counters.steps == 60
    assert again.train()["steps"] == 100
    assert resolve_checkpoint(run_dir).name == "step-000000100"
    fully_loads(resolve_checkpoint(run_dir))


def test_a_crash_before_the_rename_leaves_latest_on_the_previous_checkpoint(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    previous = short_run(run_dir)

    def crash(src, dst):
        raise KeyboardInterrupt  # the process dies here

    monkeypatch.setattr(checkpoint.os, "rename", crash)
    with pytest.raises(KeyboardInterrupt):
        resume(run_dir, 100).train()
    monkeypatch.undo()
    assert resolve_checkpoint(run_dir) == previous
    fully_loads(previous)


def test_a_crash_while_replacing_a_checkpoint_of_the_same_step_keeps_one(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Resuming a run whose budget is spent saves its step again, over the checkpoint it
    resumed from: a crash in between must not leave `latest` naming nothing."""
    short_run(run_dir)
    real_rename = checkpoint.os.rename

    def crash_on_moving_the_new_one_in(src, dst):
        if Path(src).name.startswith(".tmp-"):
            raise KeyboardInterrupt  # the process dies here
        return real_rename(src, dst)

    monkeypatch.setattr(checkpoint.os, "rename", crash_on_moving_the_new_one_in)
    trainer = resume(run_dir, 60)  # nothing left to do but the final save
    with pytest.raises(KeyboardInterrupt):
        trainer.train()
    monkeypatch.undo()
    ckpt = resolve_checkpoint(run_dir)
    assert read_meta(ckpt)["counters"]["steps"] == 60
    fully_loads(ckpt)
    again = resume(run_dir, 100)
    assert again.counters.steps == 60 and again.train()["steps"] == 100
    assert resolve_checkpoint(run_dir).name == "step-000000100"
    complete = {p.name: read_meta(p)["counters"]["steps"]
                for p in (run_dir / "checkpoints").iterdir()
                if (p / "meta.json").exists() and not p.name.startswith(".tmp-")}
    assert sorted(complete.values()) == [60, 100]


def test_a_failed_latest_update_keeps_the_previous_latest(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    previous = short_run(run_dir)
    real_replace = checkpoint.os.replace

    def fail_on_latest(src, dst):
        if Path(dst).name == "latest":
            raise OSError(5, "Input/output error")
        return real_replace(src, dst)

    monkeypatch.setattr(checkpoint.os, "replace", fail_on_latest)
    with pytest.raises(OSError, match="Input/output"):
        resume(run_dir, 100).train()
    monkeypatch.undo()
    assert (run_dir / "checkpoints" / "latest").read_text() == previous.name + "\n"
    assert resolve_checkpoint(run_dir) == previous


# -- never pickle -------------------------------------------------------------------------

def _refuse(*args, **kwargs):
    raise AssertionError("a checkpoint was unpickled")


class _RefusingUnpickler(pickle.Unpickler):
    """Stays a class: modules torch imports lazily subclass `pickle.Unpickler`."""

    def __init__(self, *args, **kwargs) -> None:
        _refuse()


def _safetensors_header(path: Path) -> dict:
    data = path.read_bytes()
    (n,) = struct.unpack("<Q", data[:8])
    return json.loads(data[8:8 + n])


@pytest.mark.parametrize("algorithm", ["d3qn", "td3"])
def test_checkpoints_are_safetensors_and_json_and_load_without_unpickling(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch, algorithm: str) -> None:
    for target, name in ((torch, "load"), (pickle, "load"), (pickle, "loads")):
        monkeypatch.setattr(target, name, _refuse)
    monkeypatch.setattr(pickle, "Unpickler", _RefusingUnpickler)
    short_run(run_dir, algorithm)
    resume(run_dir, 100).train()  # restores weights, optimizers and RNG states
    _, agent, ckpt = load_agent(str(run_dir))
    assert agent.act(np.zeros((2, 56, 56), np.uint8), explore=False) is not None

    # (TensorBoard's event files are protocol buffers, named events.out.tfevents.TIME.HOST...)
    suffixes = {p.suffix for p in run_dir.rglob("*")
                if p.is_file() and not p.name.startswith("events.out.tfevents.")}
    assert suffixes <= {".yaml", ".jsonl", ".json", ".png", ".safetensors", ""}, suffixes
    for folder in (run_dir / "checkpoints").iterdir():
        if folder.is_dir():
            assert {p.name for p in folder.iterdir()} == CHECKPOINT_FILES
            for name in ("weights.safetensors", "optim.safetensors"):
                header = _safetensors_header(folder / name)
                assert all(v["dtype"] in {"F32", "F64", "I64", "U8"}
                           for k, v in header.items() if k != "__metadata__")
            json.loads((folder / "meta.json").read_text())
    names = set(_safetensors_header(ckpt / "weights.safetensors"))
    expected = {"online", "target"} if algorithm == "d3qn" else {"actor", "critic", "target"}
    assert {n.split(".")[0] for n in names if n != "__metadata__"} == expected


# -- weights that do not fit --------------------------------------------------------------

def _edit_run_config(run_dir: Path, section: str, key: str, value) -> None:
    path = run_dir / "config.yaml"
    data = yaml.safe_load(path.read_text())
    data[section][key] = value
    path.write_text(yaml.safe_dump(data, sort_keys=False))


@pytest.mark.parametrize(("algorithm", "section", "key", "value", "network"), [
    ("dqn", "network", "features", 32, "online"),
    ("ddqn", "env", "discrete", {"steer": 5, "accel": 1, "brake": 1}, "online"),
    ("td3", "network", "hidden", 48, "actor"),
])
def test_weights_that_do_not_fit_the_config_name_the_network(
        run_dir: Path, algorithm, section, key, value, network) -> None:
    ckpt = short_run(run_dir, algorithm, steps=40)
    _edit_run_config(run_dir, section, key, value)
    with pytest.raises(CheckpointError) as info:
        resume(run_dir, 80)
    message = str(info.value)
    assert f"`{network}`" in message and str(ckpt) in message
    assert "do not fit" in message


def test_weights_of_another_algorithm_name_the_missing_network(run_dir: Path) -> None:
    ckpt = short_run(run_dir, "dqn", steps=40)
    meta = read_meta(ckpt)
    agent = make_agent(make_config("ddpg"), tuple(meta["obs_shape"]))
    with pytest.raises(CheckpointError, match="no weights for `actor`"):
        load_modules(ckpt, agent.modules(), meta)


# -- damaged files ------------------------------------------------------------------------

@pytest.mark.parametrize("damage", ["half", "header", "empty", "garbage"])
def test_a_damaged_weights_file_names_the_file(run_dir: Path, damage: str) -> None:
    ckpt = short_run(run_dir, steps=40)
    path = ckpt / "weights.safetensors"
    data = path.read_bytes()
    damaged = {"half": data[: len(data) // 2], "header": data[:20], "empty": b"",
               "garbage": bytes(np.random.default_rng(0).integers(0, 256, 4096, np.uint8))}
    path.write_bytes(damaged[damage])
    with pytest.raises(CheckpointError) as info:
        load_agent(str(run_dir))
    assert str(path) in str(info.value)
    with pytest.raises(CheckpointError) as info:
        resume(run_dir, 80)
    assert str(path) in str(info.value)


def test_a_damaged_optimizer_file_names_the_file(run_dir: Path) -> None:
    ckpt = short_run(run_dir, steps=40)
    path = ckpt / "optim.safetensors"
    path.write_bytes(path.read_bytes()[:-7])
    load_agent(str(run_dir))  # playing needs no optimizer state
    with pytest.raises(CheckpointError) as info:
        resume(run_dir, 80)
    assert str(path) in str(info.value)


def test_a_damaged_meta_file_names_the_file(run_dir: Path) -> None:
    ckpt = short_run(run_dir, steps=40)
    path = ckpt / "meta.json"
    path.write_text(path.read_text()[:100])
    with pytest.raises(CheckpointError) as info:
        load_agent(str(run_dir))
    assert str(path) in str(info.value)


def test_latest_naming_a_missing_checkpoint_is_an_error(run_dir: Path) -> None:
    short_run(run_dir, steps=40)
    (run_dir / "checkpoints" / "latest").write_text("step-000999999\n")
    with pytest.raises(CheckpointError, match="step-000999999"):
        resolve_checkpoint(run_dir)
    with pytest.raises(CheckpointError, match="does not exist"):
        resolve_checkpoint(run_dir / "elsewhere")


def test_saving_again_at_the_same_step_replaces_the_checkpoint(run_dir: Path) -> None:
    previous = short_run(run_dir)
    saved_at = read_meta(previous)["saved_at"]
    resume(run_dir, 60).train()  # the budget is spent: only the final save runs
    ckpt_dir = run_dir / "checkpoints"
    assert sorted(p.name for p in ckpt_dir.iterdir()) == ["latest", previous.name]
    assert resolve_checkpoint(run_dir) == previous
    assert read_meta(previous)["saved_at"] > saved_at
    fully_loads(previous)


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_checkpoint_files_get_the_mode_the_umask_gives(tmp_path: Path, umask: int) -> None:
    net = torch.nn.Linear(2, 2)
    previous = os.umask(umask)
    try:
        ckpt = checkpoint.save_checkpoint(tmp_path, "step-000000001", {"net": net},
                                          {"opt": torch.optim.Adam(net.parameters())}, {})
    finally:
        os.umask(previous)
    for name in CHECKPOINT_FILES:
        assert stat.S_IMODE((ckpt / name).stat().st_mode) == 0o666 & ~umask, name


# -- the best evaluation's checkpoint -------------------------------------------------------

def record_saves(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The names of the checkpoints the Trainer saves from now on, in order (it still saves)."""
    import pixeldrive.train as train_module

    saved: list[str] = []
    real_save = train_module.save_checkpoint
    monkeypatch.setattr(train_module, "save_checkpoint",
                        lambda d, name, *a: saved.append(name) or real_save(d, name, *a))
    return saved


class ScriptedEvals(Trainer):
    """Evaluations that score as told: (lap completion rate, mean return[, mean speed]) in turn."""

    def __init__(self, *args, scores, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.scores = iter(scores)

    def run_eval(self) -> dict:
        laps, ret, *speed = next(self.scores)
        self.last_eval = {"steps": self.counters.steps, "episodes": 1, "mean_progress": laps,
                          "lap_completion_rate": laps, "mean_return": ret,
                          "mean_speed": speed[0] if speed else 0.0}
        return self.last_eval


def test_best_points_at_the_checkpoint_of_the_best_evaluation_across_a_resume(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = make_config("dqn", total_steps=60, start_training_at=20, evaluation_samples=1,
                      eval_interval=20)
    with pytest.raises(CheckpointError, match="no best checkpoint yet"):
        Trainer(cfg, run_dir)  # a run folder before any evaluation
        resolve_checkpoint(run_dir / "best")
    # laps first, then return: 40 beats 20 (more laps) and 60 (same laps, less return)
    ScriptedEvals(cfg, run_dir / "a", scores=[(0.0, 50.0), (0.5, 1.0), (0.5, 0.5)]).train()
    best = resolve_checkpoint(run_dir / "a" / "best")
    assert best.name == "step-000000040" and read_meta(best)["counters"]["steps"] == 40
    assert resolve_checkpoint(run_dir / "a" / "checkpoints" / "best") == best
    assert resolve_checkpoint(run_dir / "a").name == "step-000000060"
    assert load_agent(str(run_dir / "a" / "best"))[2] == best
    fully_loads(best)

    # the best score so far survives the resume: 0.9 does not beat it, then 1 lap does
    saved = record_saves(monkeypatch)
    cfg = load_run_config(run_dir / "a").model_copy(update={"total_steps": 100})
    ScriptedEvals(cfg, run_dir / "a", resume=True, scores=[(0.5, 0.9), (1.0, 0.0)]).train()
    best = resolve_checkpoint(run_dir / "a" / "best")
    assert best.name == "step-000000100" and \
        read_meta(best)["counters"]["best_eval"] == [1.0, 0.0, 0.0]
    assert saved.count("step-000000100") == 1  # the best at the last step is the final save


def test_best_between_equal_laps_is_the_faster_and_without_laps_the_higher_return(
        run_dir: Path) -> None:
    cfg = make_config("dqn", total_steps=100, start_training_at=20, evaluation_samples=1,
                      eval_interval=20)
    # 20 and 40: no lap, so speed does not count and 20's return wins; 60 laps as many as
    # 80 and 100 but 80 is faster (at less return); 100 is as fast as 80 and no better
    ScriptedEvals(cfg, run_dir, scores=[(0.0, 50.0, 5.0), (0.0, 40.0, 30.0), (0.5, 1.0, 10.0),
                                        (0.5, 0.5, 12.0), (0.5, 0.4, 12.0)]).train()
    best = resolve_checkpoint(run_dir / "best")
    assert best.name == "step-000000080"
    assert read_meta(best)["counters"]["best_eval"] == [0.5, 12.0, 0.5]


def test_a_best_ranked_by_laps_and_return_alone_is_compared_so_after_a_resume(
        run_dir: Path) -> None:
    trainer = Trainer(make_config("dqn", total_steps=40, evaluation_samples=1), run_dir)
    trainer.counters.best_eval = [0.5, 100.0]  # as checkpoints written before speed ranked
    trainer.last_eval = {"steps": 10, "episodes": 1, "lap_completion_rate": 0.5,
                         "mean_return": 90.0, "mean_speed": 25.0}
    trainer._note_best()  # faster, but its (laps, return) is lower
    assert trainer.counters.best_eval == [0.5, 100.0] and not trainer._best_pending
    trainer.last_eval = {**trainer.last_eval, "mean_return": 110.0}
    trainer._note_best()
    assert trainer.counters.best_eval == [0.5, 25.0, 110.0] and trainer._best_pending


# -- pruning old checkpoints ----------------------------------------------------------------

def test_prune_keeps_the_newest_and_whatever_latest_and_best_name(tmp_path: Path) -> None:
    for step in (10, 20, 30, 40, 50):
        (tmp_path / f"step-{step:09d}").mkdir()
        (tmp_path / f"step-{step:09d}" / "meta.json").write_text("{}")
    (tmp_path / "step-000000060").mkdir()  # no meta.json: not a checkpoint, left alone
    (tmp_path / ".tmp-step-000000070-1").mkdir()  # a save in progress, left to its owner
    checkpoint.mark_best(tmp_path, "step-000000020")
    atomic_write_text(tmp_path / "latest", "step-000000050\n")
    removed = checkpoint.prune_checkpoints(tmp_path, keep=2)
    assert removed == ["step-000000010", "step-000000030"]
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == [".tmp-step-000000070-1", "best", "latest", "step-000000020",
                    "step-000000040", "step-000000050", "step-000000060"]
    assert checkpoint.prune_checkpoints(tmp_path, keep=2) == []
    with pytest.raises(ValueError, match="at least 1"):
        checkpoint.prune_checkpoints(tmp_path, keep=0)


def test_training_keeps_keep_checkpoints_and_the_best(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saves(monkeypatch)
    cfg = make_config("dqn", total_steps=100, start_training_at=20, evaluation_samples=1,
                      eval_interval=20, snapshot_interval=1, keep_checkpoints=2)
    # the best evaluation is the first one (step 20); every later one is worse
    ScriptedEvals(cfg, run_dir, scores=[(1.0, 9.0)] + [(0.0, 0.0)] * 4).train()
    assert len(saved) > 4 and saved[0] < "step-000000021"
    assert saved.count("step-000000100") == 1  # the last episode's snapshot is the final save
    # an evaluation at an episode's end that is the best and a snapshot: one save, and the
    # checkpoint counts the episode that ended
    assert len(saved) == len(set(saved))
    names = sorted(p.name for p in (run_dir / "checkpoints").glob("step-*"))
    best = resolve_checkpoint(run_dir / "best")
    assert best.name <= "step-000000021" and best.name in saved
    assert read_meta(best)["counters"]["episodes"] == read_meta(best)["counters"]["steps"] // 20
    assert names == sorted({best.name, *saved[-2:]})
    assert resolve_checkpoint(run_dir).name == "step-000000100"
    fully_loads(best)
    assert not list((run_dir / "checkpoints").glob(".pruned-*"))

    # null keeps every checkpoint
    saved.clear()
    cfg = cfg.model_copy(update={"keep_checkpoints": None})
    ScriptedEvals(cfg, run_dir / "all", scores=[(1.0, 9.0)] + [(0.0, 0.0)] * 4).train()
    assert sorted(p.name for p in (run_dir / "all" / "checkpoints").glob("step-*")) == \
        sorted(set(saved))


class StopAtFirstEval(ScriptedEvals):
    """SIGTERM arrives during the first evaluation, which falls on an episode's last step."""

    def run_eval(self) -> dict:
        import signal

        os.kill(os.getpid(), signal.SIGTERM)
        return super().run_eval()


def test_a_stop_at_an_episode_end_with_a_best_and_a_snapshot_saves_that_step_once(
        run_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saves(monkeypatch)
    cfg = make_config("dqn", total_steps=100, start_training_at=20, evaluation_samples=1,
                      eval_interval=20, snapshot_interval=1)
    result = StopAtFirstEval(cfg, run_dir, scores=[(1.0, 9.0)]).train()
    assert result["stop_reason"] == "SIGTERM" and result["steps"] == 20
    assert saved == ["step-000000020"]  # the final save alone: best, snapshot and stop at once
    best = resolve_checkpoint(run_dir / "best")
    assert best.name == "step-000000020" and read_meta(best)["counters"]["episodes"] == 1
