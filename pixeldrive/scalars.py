"""Scalar curves of a run for TensorBoard (and Weights & Biases when asked), keyed by env steps.

The Trainer hands every figure it has to one `ScalarLogger`: episode returns and lengths, each
update's losses and Q values (averaged over the updates between two writes), the exploration
rate, the learning rates, updates and env steps per second, and every evaluation's laps,
progress and speed against the expert. TensorBoard event files go into the run folder
(`tensorboard --logdir runs/`); the writer flushes every `flush_secs` seconds, not per scalar,
so logging costs next to nothing. Both backends are imported only when a run asks for them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

#: the evaluation figures every evaluation writes, as `eval/<name>`
EVAL_FIELDS = ("mean_return", "mean_progress", "lap_completion_rate", "mean_speed",
               "speed_vs_expert", "off_track_rate")


def _tensorboard_writer(log_dir: Path, purge_step: int | None, flush_secs: float):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as exc:  # torch's writer needs the tensorboard package
        raise ImportError("tensorboard: true needs the tensorboard package: pip install "
                          "tensorboard, or set tensorboard: false in the config") from exc
    return SummaryWriter(str(log_dir), purge_step=purge_step, flush_secs=flush_secs)


def _wandb_run(project: str, run_dir: Path, config: Mapping[str, Any], resume: bool):
    try:
        import wandb
    except ImportError as exc:
        raise ImportError(f"wandb: {project!r} needs the wandb package: pip install wandb, or "
                          "remove wandb from the config") from exc
    return wandb.init(project=project, name=run_dir.name, dir=str(run_dir), config=dict(config),
                      id=run_dir.name, resume="allow" if resume else None)


class ScalarLogger:
    """Writes scalars keyed by env steps to TensorBoard and/or W&B; a no-op with neither.

    `update(metrics)` after each agent update accumulates its losses; `write_updates(step)`
    writes their means with the throughput since the last write. `resume_step` (a resumed
    run's restored step) drops the events a killed session wrote after its last checkpoint:
    those past that step (the checkpoint's own step was logged before it was saved).
    """

    def __init__(self, run_dir: Path, tensorboard: bool = True, wandb_project: str | None = None,
                 config: Mapping[str, Any] | None = None, resume_step: int | None = None,
                 flush_secs: float = 30.0) -> None:
        purge = None if resume_step is None else resume_step + 1
        self._tb = _tensorboard_writer(run_dir, purge, flush_secs) if tensorboard else None
        self._wandb = (_wandb_run(wandb_project, run_dir, config or {}, resume_step is not None)
                       if wandb_project else None)
        self._sums: dict[str, float] = {}
        self._updates = 0
        self._mark: tuple[float, int, int] | None = None  # (time, steps, updates) of last write

    @property
    def active(self) -> bool:
        return self._tb is not None or self._wandb is not None

    def scalars(self, values: Mapping[str, float | None], step: int) -> None:
        """Write each value that is a number under its tag at env step `step`."""
        clean = {k: float(v) for k, v in values.items()
                 if isinstance(v, (int, float)) and not isinstance(v, bool) and v == v}
        if not clean:
            return
        if self._tb is not None:
            for tag, value in clean.items():
                self._tb.add_scalar(tag, value, step)
        if self._wandb is not None:
            self._wandb.log({**clean, "env_steps": step}, step=step)

    def update(self, metrics: Mapping[str, float]) -> None:
        for k, v in metrics.items():
            self._sums[k] = self._sums.get(k, 0.0) + float(v)
        self._updates += 1

    def write_updates(self, steps: int, updates: int, agent: Any) -> None:
        """The mean of each update metric since the last call, the agent's learning rates
        (`train/learning_rate/<optimizer>`) and exploration rate, and updates and env steps
        per second since the last call."""
        now = time.perf_counter()
        row: dict[str, float | None] = {f"train/{k}": v / self._updates
                                        for k, v in self._sums.items()} if self._updates else {}
        row.update({f"train/learning_rate/{k}": v
                    for k, v in learning_rates(agent.optimizers()).items()})
        row["train/exploration"] = agent.exploration_value
        if self._mark is not None and now > self._mark[0] and steps > self._mark[1]:
            dt = now - self._mark[0]
            row["time/env_steps_per_s"] = (steps - self._mark[1]) / dt
            row["time/updates_per_s"] = (updates - self._mark[2]) / dt
        self._mark = (now, steps, updates)
        self._sums, self._updates = {}, 0
        self.scalars(row, steps)

    def episode(self, row: Mapping[str, Any]) -> None:
        """One line of episodes.jsonl."""
        self.scalars({"episode/return": row["return"], "episode/length": row["episode_steps"],
                      "episode/mean100": row["mean100"], "episode/progress": row.get("progress")},
                     row["steps"])

    def evaluation(self, result: Mapping[str, Any]) -> None:
        """One evaluation's summary (a line of evals.jsonl, `steps` included)."""
        self.scalars({f"eval/{k}": result.get(k) for k in EVAL_FIELDS}, result["steps"])

    def close(self) -> None:
        if self._tb is not None:
            self._tb.close()
            self._tb = None
        if self._wandb is not None:
            self._wandb.finish()
            self._wandb = None


def learning_rates(optimizers: Mapping[str, Any]) -> dict[str, float]:
    """Each optimizer's current learning rate (its first parameter group's)."""
    return {name: float(opt.param_groups[0]["lr"]) for name, opt in optimizers.items()}
