"""A run folder's own config, and what a run that failed at its start leaves (nothing)."""

from __future__ import annotations

import shutil
from pathlib import Path

from .checkpoint import CheckpointError
from .config import TrainConfig, read_yaml, validate_config


def load_run_config(run_dir: Path) -> TrainConfig:
    path = run_dir / "config.yaml"
    if not path.exists():
        meta = run_dir / "meta.json"
        if meta.is_file() and "policy_only" in meta.read_text(encoding="utf-8", errors="replace"):
            raise CheckpointError(f"{run_dir} is an exported policy (the policy network alone, "
                                  "no critic or optimizer state): it cannot be resumed; use it "
                                  "with eval or play, or resume the run it was exported from")
        raise FileNotFoundError(f"{run_dir} is not a run folder (no config.yaml)")
    return validate_config(read_yaml(path), str(path))


def discard_failed_run(run_dir: Path, made_dir: bool) -> None:
    """A fresh run that failed before its first checkpoint leaves nothing that blocks starting
    it again: its folder goes (if the run made it), else the files a run writes."""
    checkpoints = run_dir / "checkpoints"
    if (checkpoints / "latest").is_file():
        return  # something `--resume` accepts
    if made_dir:
        shutil.rmtree(run_dir, ignore_errors=True)
        return
    for name in ("config.yaml", "episodes.jsonl", "evals.jsonl", "demonstrations.json",
                 "report.json", "report.png"):
        (run_dir / name).unlink(missing_ok=True)
    shutil.rmtree(checkpoints, ignore_errors=True)
