"""Checkpoints: safetensors weights and optimizer tensors plus a JSON sidecar; never pickle.

A checkpoint is a folder, written under a temporary name and renamed into place when
complete, so a crash (even `kill -9`) leaves either the previous checkpoint or the new one,
never half of one. `latest` in the checkpoints folder names the newest complete checkpoint
and is replaced atomically too.

    checkpoints/step-000120000/
        weights.safetensors   every network (targets included), shared tensors stored once
        optim.safetensors     optimizer state tensors and the torch RNG state (none in an export)
        meta.json             config, counters, exploration state, numpy RNG states, aliases,
                              and `files`: the SHA-256 of every other file, checked on load

A checkpoint without `files` (written before they were recorded) still loads, with a warning
that its weights cannot be checked; `rehash_checkpoint` adds them without touching the weights.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
import warnings
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import nn

from .fileio import atomic_write_text, fsync_dir

FORMAT_VERSION = 1
REPLACED_PREFIX = ".replaced-"  # a checkpoint being replaced by one of the same name
TMP_PREFIX = ".tmp-"  # a checkpoint being written; `remove_stale_temporaries` clears dead ones


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be loaded: names the path and what is wrong."""


def _default_file_mode() -> int:
    """What `open()` would give a new file under the current umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _flatten_modules(modules: dict[str, nn.Module]) -> tuple[dict[str, torch.Tensor],
                                                            dict[str, str]]:
    """All state-dict tensors by `module.key`; a tensor shared by two names is stored once."""
    tensors: dict[str, torch.Tensor] = {}
    aliases: dict[str, str] = {}
    seen: dict[tuple[int, int, tuple[int, ...]], str] = {}
    for name, module in modules.items():
        for key, t in module.state_dict(keep_vars=False).items():
            full = f"{name}.{key}"
            ident = (t.untyped_storage().data_ptr(), t.storage_offset(), tuple(t.shape))
            if ident in seen and t.numel() > 0:
                aliases[full] = seen[ident]
                continue
            seen[ident] = full
            tensors[full] = t.detach().cpu().contiguous()
    return tensors, aliases


def _flatten_optimizers(optimizers: dict[str, torch.optim.Optimizer]
                        ) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    tensors: dict[str, torch.Tensor] = {}
    meta: dict[str, Any] = {}
    for name, opt in optimizers.items():
        sd = opt.state_dict()
        scalars: dict[str, dict[str, Any]] = {}
        for idx, state in sd["state"].items():
            for key, value in state.items():
                if isinstance(value, torch.Tensor):
                    tensors[f"{name}.{idx}.{key}"] = value.detach().cpu().contiguous()
                else:
                    scalars.setdefault(str(idx), {})[key] = value
        meta[name] = {"param_groups": sd["param_groups"], "scalars": scalars,
                      "indices": [str(i) for i in sd["state"]]}
    return tensors, meta


def save_checkpoint(directory: Path, name: str, modules: dict[str, nn.Module],
                    optimizers: dict[str, torch.optim.Optimizer], meta: dict[str, Any]) -> Path:
    """Write checkpoint `name` under `directory` atomically and point `latest` at it."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    final = directory / name
    tmp = directory / f"{TMP_PREFIX}{name}-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    weights, aliases = _flatten_modules(modules)
    save_file(weights, str(tmp / "weights.safetensors"))
    opt_tensors, opt_meta = _flatten_optimizers(optimizers)
    if optimizers:  # a policy-only export holds no optimizer state: nothing to resume from
        opt_tensors["rng.torch"] = torch.get_rng_state()
        save_file(opt_tensors, str(tmp / "optim.safetensors"))
    full_meta = {"format_version": FORMAT_VERSION, "saved_at": time.time(), **meta,
                 "aliases": aliases, "optimizers": opt_meta, "files": file_hashes(tmp)}
    with open(tmp / "meta.json", "w") as f:
        json.dump(full_meta, f, indent=1)
    mode = _default_file_mode()
    for child in tmp.iterdir():
        # safetensors creates its files 0600: a checkpoint to ship or share should be
        # readable as any file written here would be
        os.chmod(child, mode)
        with open(child, "rb") as f:
            os.fsync(f.fileno())
    # Replacing a checkpoint of the same name: the old one steps aside (where
    # `resolve_checkpoint` still finds it) until the new one is in place.
    aside = directory / f"{REPLACED_PREFIX}{name}"
    if final.exists():
        if aside.exists():
            shutil.rmtree(aside)
        os.rename(final, aside)
    os.rename(tmp, final)
    fsync_dir(directory)
    atomic_write_text(directory / "latest", name + "\n")
    if aside.exists():
        shutil.rmtree(aside)
    return final


def sha256_file(path: Path) -> str:
    """The SHA-256 of a file, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_hashes(ckpt: Path) -> dict[str, str]:
    """The SHA-256 of every file of a checkpoint folder but its meta.json, by name."""
    return {p.name: sha256_file(p) for p in sorted(Path(ckpt).iterdir())
            if p.is_file() and p.name != "meta.json"}


def rehash_checkpoint(ckpt: Path) -> dict[str, str]:
    """Record the hashes of a checkpoint written without them (its weights stay as they are);
    returns them."""
    ckpt = Path(ckpt)
    meta = read_meta(ckpt)
    meta["files"] = file_hashes(ckpt)
    atomic_write_text(ckpt / "meta.json", json.dumps(meta, indent=1))
    return meta["files"]


def remove_stale_temporaries(directory: Path) -> list[str]:
    """Remove the temporary folders of saves that died (`.tmp-NAME-PID` whose process is
    gone, `.pruned-NAME` a prune left half-removed); returns the names removed. A save in
    progress in a living process keeps its folder."""
    directory = Path(directory)
    removed = []
    if not directory.is_dir():
        return removed
    for p in directory.iterdir():
        if not p.is_dir():
            continue
        if p.name.startswith(TMP_PREFIX):
            pid = p.name.rpartition("-")[2]
            if pid.isdigit() and int(pid) != os.getpid() and _process_alive(int(pid)):
                continue
        elif not p.name.startswith(".pruned-"):
            continue
        shutil.rmtree(p, ignore_errors=True)
        removed.append(p.name)
    return sorted(removed)


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def mark_best(directory: Path, name: str) -> None:
    """Point `best` in the checkpoints folder at checkpoint `name` (atomically)."""
    atomic_write_text(Path(directory) / "best", name + "\n")


def prune_checkpoints(directory: Path, keep: int) -> list[str]:
    """Remove all but the newest `keep` checkpoints in `directory`; the ones `latest` and
    `best` name always stay. Returns the names removed.

    Only complete checkpoints (`step-*` with meta.json) count: a temporary folder of a save
    in progress, or one stepping aside for its replacement, is left to the save that owns it.
    """
    if keep < 1:
        raise ValueError(f"keep must be at least 1, got {keep}")
    directory = Path(directory)
    steps = sorted(p.name for p in directory.glob("step-*") if (p / "meta.json").is_file())
    pinned = set()
    for pointer in ("latest", "best"):
        try:
            pinned.add((directory / pointer).read_text().strip())
        except OSError:
            pass
    doomed = [n for n in steps[:-keep] if n not in pinned]
    for name in doomed:
        # renamed aside first, so a reader never opens a half-removed checkpoint
        aside = directory / f".pruned-{name}"
        os.rename(directory / name, aside)
        shutil.rmtree(aside, ignore_errors=True)
    return doomed


def _follow(pointer: Path) -> Path:
    name = pointer.read_text().strip()
    for target in (pointer.parent / name, pointer.parent / f"{REPLACED_PREFIX}{name}"):
        if (target / "meta.json").exists():
            return target
    raise CheckpointError(f"{pointer} names {name}, which is missing or incomplete")


def resolve_checkpoint(path: str | os.PathLike) -> Path:
    """A checkpoint folder from itself, a checkpoints folder (its `latest`), or a run folder;
    `RUN/best` (or `RUN/checkpoints/best`) is the checkpoint of the run's best evaluation."""
    p = Path(path)
    if (p / "meta.json").exists():
        return p
    if p.name in ("best", "latest"):
        for pointer in (p, p.parent / "checkpoints" / p.name):
            if pointer.is_file():
                return _follow(pointer)
        if p.name == "best" and ((p.parent / "checkpoints").is_dir()
                                 or (p.parent / "config.yaml").is_file()):
            raise CheckpointError(f"{p.parent} has no best checkpoint yet: it is marked at "
                                  "the first evaluation during training (eval_interval)")
    for base in (p, p / "checkpoints"):
        if (base / "latest").is_file():
            return _follow(base / "latest")
    if not p.exists():
        raise CheckpointError(f"checkpoint {p} does not exist")
    raise CheckpointError(f"{p} is not a checkpoint (no meta.json) nor a run folder with "
                          "checkpoints/latest")


def read_meta(ckpt: Path) -> dict[str, Any]:
    path = Path(ckpt) / "meta.json"
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise CheckpointError(f"{path} is not UTF-8 text ({exc.reason} at byte {exc.start}); "
                              "the checkpoint is damaged: save or export it again") from None
    except (OSError, json.JSONDecodeError, RecursionError) as exc:
        raise CheckpointError(f"{path} is unreadable: {exc}") from None
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path} holds a JSON {type(meta).__name__}, not the object of "
                              "a checkpoint's metadata")
    if meta.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{ckpt} has format version {meta.get('format_version')}, "
                              f"this pixeldrive reads version {FORMAT_VERSION}")
    return meta


def verify_file(path: Path, meta: dict[str, Any]) -> None:
    """Check a checkpoint file against the SHA-256 its meta.json records; one recorded
    without hashes is loaded with a warning."""
    hashes = meta.get("files")
    if hashes is None:
        warnings.warn(f"{path.parent} records no file hashes (saved by an older pixeldrive): "
                      "its weights cannot be checked for damage; re-save it or run "
                      "`pixeldrive export` on it to add them", stacklevel=3)
        return
    if not isinstance(hashes, dict) or not isinstance(hashes.get(path.name), str):
        raise CheckpointError(f"{path.parent / 'meta.json'}: field `files` records no SHA-256 "
                              f"of {path.name}; the checkpoint is damaged: save it again")
    try:
        actual = sha256_file(path)
    except OSError as exc:
        raise CheckpointError(f"{path} is unreadable: {exc}") from None
    if actual != hashes[path.name]:
        raise CheckpointError(f"{path} does not match the SHA-256 its meta.json records: the "
                              "file is damaged or was changed; save, copy or download the "
                              "checkpoint again")


def _load_tensors(path: Path, meta: dict[str, Any]) -> dict[str, torch.Tensor]:
    verify_file(path, meta)
    try:
        return load_file(str(path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"{path} is corrupt or truncated: {exc}") from None


def load_modules(ckpt: Path, modules: dict[str, nn.Module], meta: dict[str, Any],
                 only: tuple[str, ...] | None = None) -> None:
    """Load weights into `modules` (all of them, or those named in `only`)."""
    tensors = _load_tensors(ckpt / "weights.safetensors", meta)
    for alias, source in meta.get("aliases", {}).items():
        if source in tensors:
            tensors[alias] = tensors[source]
    for name, module in modules.items():
        if only is not None and name not in only:
            continue
        prefix = f"{name}."
        sd = {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}
        if not sd:
            raise CheckpointError(f"{ckpt} holds no weights for `{name}`")
        try:
            module.load_state_dict(sd, strict=True)
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()
            detail = "; ".join(line.strip() for line in first[1:4]) or first[0]
            raise CheckpointError(
                f"{ckpt}: the weights of `{name}` do not fit the network its config builds "
                f"({detail})") from None


def load_optimizers(ckpt: Path, optimizers: dict[str, torch.optim.Optimizer],
                    meta: dict[str, Any]) -> None:
    tensors = _load_tensors(ckpt / "optim.safetensors", meta)
    for name, opt in optimizers.items():
        m = meta["optimizers"][name]
        state: dict[int, dict[str, Any]] = {}
        for idx in m["indices"]:
            entry: dict[str, Any] = dict(m["scalars"].get(idx, {}))
            prefix = f"{name}.{idx}."
            for k, v in tensors.items():
                if k.startswith(prefix):
                    entry[k[len(prefix):]] = v
            state[int(idx)] = entry
        opt.load_state_dict({"state": state, "param_groups": m["param_groups"]})
    if "rng.torch" in tensors:
        torch.set_rng_state(tensors["rng.torch"])
