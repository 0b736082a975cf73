"""TensorBoard (and W&B) scalars of a run: read back from the event files, at the env steps."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from torch.utils.tensorboard import SummaryWriter
from training_testlib import EPISODE_STEPS, make_config

from pixeldrive.train import Trainer


def read_events(run_dir: Path) -> dict[str, list[tuple[int, float]]]:
    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    return {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


def jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_a_run_writes_its_scalars_keyed_by_env_steps(run_dir: Path) -> None:
    cfg = make_config("dqn", total_steps=200, start_training_at=40, eval_interval=100,
                      snapshot_interval=100, evaluation_samples=1)
    Trainer(cfg, run_dir).train()
    events = read_events(run_dir)
    episodes, evals = jsonl(run_dir / "episodes.jsonl"), jsonl(run_dir / "evals.jsonl")

    steps = [EPISODE_STEPS * (i + 1) for i in range(200 // EPISODE_STEPS)]
    assert [s for s, _ in events["episode/return"]] == steps
    assert [v for _, v in events["episode/return"]] == pytest.approx(
        [e["return"] for e in episodes])
    assert {v for _, v in events["episode/length"]} == {EPISODE_STEPS}
    # losses and Q only once updates began (step 40: the first update's episode ends there)
    assert [s for s, _ in events["train/loss"]] == [s for s in steps if s >= 40]
    assert "train/q" in events and "train/grad_norm" in events
    lr = cfg.optimizer.learning_rate
    assert [v for _, v in events["train/learning_rate/q"]] == pytest.approx([lr] * len(steps))
    assert [s for s, _ in events["train/exploration"]] == steps
    # throughput from the second write on, over the same seconds: updates per env step is 1/20
    # in the window that holds the first update (step 40), then one update every step
    assert [s for s, _ in events["time/env_steps_per_s"]] == steps[1:]
    assert all(v > 0 for _, v in events["time/env_steps_per_s"])
    ratios = [u / e for (_, u), (_, e) in zip(events["time/updates_per_s"],
                                              events["time/env_steps_per_s"], strict=True)]
    assert ratios == pytest.approx([1 / EPISODE_STEPS] + [1.0] * (len(steps) - 2))

    for name in ("lap_completion_rate", "mean_progress", "speed_vs_expert", "mean_return"):
        logged = [(e["steps"], e[name]) for e in evals if e[name] is not None]
        assert [(s, pytest.approx(v)) for s, v in events.get(f"eval/{name}", [])] == logged
    assert [s for s, _ in events["eval/mean_progress"]] == [100, 200]


def test_a_resume_drops_the_events_past_its_checkpoint(run_dir: Path) -> None:
    cfg = make_config("dqn", total_steps=60, start_training_at=20, evaluation_samples=0)
    Trainer(cfg, run_dir).train()
    # a session killed after logging step 80, before its checkpoint there
    killed = SummaryWriter(str(run_dir))
    killed.add_scalar("episode/return", 1234.0, 80)
    killed.close()
    Trainer(cfg.model_copy(update={"total_steps": 100}), run_dir, resume=True).train()
    events = read_events(run_dir)
    assert [s for s, _ in events["episode/return"]] == [20, 40, 60, 80, 100]
    assert 1234.0 not in [v for _, v in events["episode/return"]]


def test_tensorboard_false_writes_no_event_file(run_dir: Path) -> None:
    cfg = make_config("dqn", total_steps=40, start_training_at=20, evaluation_samples=0,
                      tensorboard=False)
    Trainer(cfg, run_dir).train()
    assert not list(run_dir.glob("events.out.tfevents.*"))


class FakeWandb(types.ModuleType):
    """What the logger uses of wandb: init → a run with log and finish."""

    def __init__(self) -> None:
        super().__init__("wandb")
        self.inits: list[dict] = []
        self.logged: list[tuple[int, dict]] = []
        self.finished = 0

    def init(self, **kwargs):
        self.inits.append(kwargs)
        fake = self

        class Run:
            def log(self, values: dict, step: int) -> None:
                fake.logged.append((step, values))

            def finish(self) -> None:
                fake.finished += 1
        return Run()


def test_wandb_gets_the_same_scalars_when_a_project_is_named(run_dir: Path, monkeypatch) -> None:
    fake = FakeWandb()
    monkeypatch.setitem(sys.modules, "wandb", fake)
    cfg = make_config("td3", total_steps=60, start_training_at=20, evaluation_samples=1,
                      eval_interval=0, tensorboard=False, wandb="pixeldrive-tests")
    Trainer(cfg, run_dir).train()
    assert [i["project"] for i in fake.inits] == ["pixeldrive-tests"]
    assert fake.inits[0]["config"]["algorithm"] == "td3" and fake.finished == 1
    returns = [(s, v["episode/return"]) for s, v in fake.logged if "episode/return" in v]
    assert [s for s, _ in returns] == [20, 40, 60]
    assert any("train/critic_loss" in v and "train/actor_loss" in v for _, v in fake.logged)
    assert [s for s, v in fake.logged if "eval/mean_progress" in v] == [60]


def test_wandb_named_but_missing_says_how_to_get_it(run_dir: Path, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "wandb", None)  # import wandb raises ImportError
    cfg = make_config("dqn", total_steps=20, wandb="p", tensorboard=False)
    with pytest.raises(ImportError, match="pip install wandb"):
        Trainer(cfg, run_dir).train()
