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
    cfg = checkpoint_config(ckpt, meta).model_copy(update={"device": device})
    agent = make_agent(cfg, tuple(meta["obs_shape"]), meta.get("n_actions"), device,
                       np.random.default_rng(0), action_bounds=meta.get("action_bounds"))
    only = meta.get("policy_only")
    if only is not None and only not in agent.modules():
        raise CheckpointError(f"{ckpt / 'meta.json'}: field `policy_only` is {only!r}, not one "
                              f"of {cfg.algorithm}'s networks ({', '.join(agent.modules())})")
    load_modules(ckpt, agent.modules(), meta, only=(only,) if only else None)
    agent.train_mode(False)
    return cfg, agent, ckpt


def checkpoint_config(ckpt: Path, meta: dict) -> TrainConfig:
    """The config a checkpoint's meta.json records, checked against the fields beside it that
    size the networks (`obs_shape`, `n_actions`); a mismatch names meta.json and the field."""
    where = ckpt / "meta.json"
    if not isinstance(meta.get("config"), dict):
        raise CheckpointError(f"{where}: field `config` is missing or not a mapping; the "
                              "checkpoint is damaged: save or export it again")
    try:
        cfg = validate_config(meta["config"], str(where))
    except ConfigError as exc:
        raise CheckpointError(f"{ckpt}: its config no longer validates: {exc}") from None
    shape = meta.get("obs_shape")
    if not (isinstance(shape, list) and 1 <= len(shape) <= 3
            and all(isinstance(n, int) and not isinstance(n, bool) and 0 < n <= 4096
                    for n in shape)):
        raise CheckpointError(f"{where}: field `obs_shape` is {shape!r}, not a list of 1 to 3 "
                              "sizes; the checkpoint is damaged: save or export it again")
    aliases = meta.get("aliases", {})
    if not (isinstance(aliases, dict)
            and all(isinstance(k, str) and isinstance(v, str) for k, v in aliases.items())):
        raise CheckpointError(f"{where}: field `aliases` is not a mapping of tensor names; the "
                              "checkpoint is damaged: save or export it again")
    n = meta.get("n_actions")
    expected = cfg.env.discrete.n_actions if cfg.discrete else None
    if cfg.discrete and not (isinstance(n, int) and not isinstance(n, bool) and n > 0):
        raise CheckpointError(f"{where}: field `n_actions` is {n!r}; {cfg.algorithm} needs the "
                              "action count it was trained with: save or export it again")
    if (not cfg.discrete and n is not None) or (cfg.env.source == "sim" and n != expected):
        raise CheckpointError(f"{where}: field `n_actions` is {n!r}, but its config "
                              f"({cfg.algorithm}, env.discrete) makes {expected!r}; the "
                              "checkpoint is damaged: save or export it again")
    return cfg


def check_source_trusted(cfg: TrainConfig, ckpt: Path, trusted: bool) -> None:
    """A checkpoint whose `env.source` names a module (`gym:MODULE:ID`) would make gymnasium
    import that module to build its env: refused unless the user says it is trusted."""
    env_id = cfg.env.source.partition(":")[2]
    if ":" in env_id and not trusted:
        module = env_id.partition(":")[0]
        raise CheckpointError(
            f"{ckpt / 'meta.json'}: field `config.env.source` is {cfg.env.source!r}, which "
            f"imports the Python module {module!r} (running its code); pass --trust-source "
            "if you trust this checkpoint (see docs/security.md)")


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
