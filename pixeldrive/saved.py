"""Saved agents: load a checkpoint (or the shipped `pretrained` one) for evaluation or play,
and export a checkpoint's policy network alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .agents import Agent, make_agent
from .checkpoint import (
    CheckpointError,
    load_modules,
    read_meta,
    resolve_checkpoint,
    save_checkpoint,
)
from .config import ConfigError, TrainConfig, validate_config


def resolve(name_or_path: str) -> Path:
    """`pretrained` (or `pretrained/NAME`) names the shipped agent; anything else is a path."""
    if name_or_path == "pretrained" or name_or_path.startswith("pretrained/"):
        from . import models

        base = Path(models.__file__).resolve().parent / "pretrained"
        sub = name_or_path.partition("/")[2]
        return resolve_checkpoint(base / sub if sub else base)
    return resolve_checkpoint(name_or_path)


def load_agent(name_or_path: str, device: str = "cpu") -> tuple[TrainConfig, Agent, Path]:
    """The agent of a checkpoint with its weights, in evaluation mode."""
    ckpt = resolve(name_or_path)
    meta = read_meta(ckpt)
    try:
        cfg = validate_config(meta["config"], f"{ckpt}/meta.json")
    except ConfigError as exc:
        raise CheckpointError(f"{ckpt}: its config no longer validates: {exc}") from None
    cfg = cfg.model_copy(update={"device": device})
    agent = make_agent(cfg, tuple(meta["obs_shape"]), meta.get("n_actions"), device,
                       np.random.default_rng(0))
    only = meta.get("policy_only")
    load_modules(ckpt, agent.modules(), meta, only=(only,) if only else None)
    agent.train_mode(False)
    return cfg, agent, ckpt


def export_policy(name_or_path: str, out: str | Path, name: str | None = None
                  ) -> tuple[TrainConfig, Path]:
    """Write the policy network of a checkpoint alone (no critic, targets or optimizer state)
    as a checkpoint under `out` that `load_agent` reads, for evaluation and play only; it is
    named `name` (default: the source checkpoint's name) and becomes `out`'s latest.
    Returns the agent's config and the written checkpoint.

    A TD3 checkpoint of the default size holds 35 MB of weights; its actor alone, 14 MB.
    """
    cfg, agent, ckpt = load_agent(name_or_path)
    meta = read_meta(ckpt)
    module = "online" if "online" in agent.modules() else "actor"
    keep = {k: v for k, v in meta.items()
            if k not in ("aliases", "optimizers", "format_version", "saved_at")}
    # an export of an export still names the checkpoint the policy was trained in
    keep.update(policy_only=module, exported_from=meta.get("exported_from", str(ckpt)))
    return cfg, save_checkpoint(Path(out), name or ckpt.name, {module: agent.modules()[module]},
                                {}, keep)
