"""Fuzz cases for everything pixeldrive reads from outside: configs, game profiles, `--set`
values, checkpoint meta.json, dataset manifests and command lines.

Each target takes a `random.Random` and a scratch folder, feeds one mutated input to the
code that reads it, and returns an outcome: "accepted", "clean" (one error of the kinds the
CLI prints as a line, naming the file, field or option it rejects), "unnamed" (such an error
that names none of them) or "traceback" (anything else). `benchmarks/fuzz.py` runs thousands;
`tests/training/test_fuzz_inputs.py` a few of each under hypothesis.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import random
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[1]
PRETRAINED = REPO / "models" / "pretrained" / "td3-imitation"

ODD_VALUES: list[Any] = [
    None, True, False, 0, -1, 1e308, -1e308, float("nan"), "", "x", "0-", "-5", "gym:",
    "gym:a:b", "1-x", [], [1, "a"], {}, {"a": 1}, "\x00", "é", "[1,2", 2**70, "cuda", "foo",
]
JUNK = ":-[]{}#&*!|>'\"%@`\n\t\\\x00é"


class Outcome:
    ACCEPTED, CLEAN, UNNAMED, TRACEBACK = "accepted", "clean", "unnamed", "traceback"


DEEP = "__deep__"  # stands for a list nested thousands deep, spliced into the text


def with_deep(text: str) -> str:
    """The text with every DEEP marker (quoted or not) a flow list nested 5,000 deep."""
    nested = "[" * 5000 + "]" * 5000
    return text.replace(f'"{DEEP}"', nested).replace(DEEP, nested)


def mutate(data: Any, rng: random.Random, ops: int = 3) -> Any:
    """`data` (a JSON-like tree) with a few random edits: fields deleted, renamed, replaced by
    odd values or nested thousands deep, numbers scaled, fields added."""
    data = copy.deepcopy(data)
    for _ in range(rng.randint(1, ops)):
        paths: list[list] = []
        todo: list[tuple[Any, list]] = [(data, [])]
        while todo:  # not into a value an earlier edit nested thousands deep
            node, path = todo.pop()
            items = node.items() if isinstance(node, dict) else enumerate(node) \
                if isinstance(node, list) and len(path) < 12 else ()
            for k, v in items:
                paths.append([*path, k])
                todo.append((v, [*path, k]))
        if not paths:
            return rng.choice(ODD_VALUES)
        path = rng.choice(paths)
        parent = data
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        op = rng.choice(["delete", "rename", "replace", "scale", "add", "deep"])
        if op == "delete" and isinstance(parent, dict):
            del parent[key]
        elif op == "rename" and isinstance(parent, dict):
            parent[str(key) + rng.choice(["_", "s", "X"])] = parent.pop(key)
        elif op == "replace":
            parent[key] = rng.choice(ODD_VALUES)
        elif op == "scale" and isinstance(parent[key], int | float) \
                and not isinstance(parent[key], bool):
            parent[key] = parent[key] * rng.choice([-1, 0, 1000, 1e9, -0.5])
        elif op == "add" and isinstance(parent, dict):
            parent["".join(rng.choice("abz_.") for _ in range(rng.randint(1, 5)))] = \
                rng.choice(ODD_VALUES)
        elif op == "deep":
            parent[key] = DEEP
    return data


def corrupt_text(text: str, rng: random.Random) -> bytes:
    """The text's bytes, sometimes cut, with junk or non-UTF-8 bytes inserted."""
    data = with_deep(text).encode("utf-8", "surrogatepass")
    op = rng.choice(["none", "cut", "junk", "bytes", "deep"])
    at = rng.randint(0, len(data))
    if op == "cut":
        return data[:at]
    if op == "junk":
        return data[:at] + "".join(rng.choice(JUNK) for _ in range(4)).encode() + data[at:]
    if op == "bytes":
        return data[:at] + bytes(rng.randrange(128, 256) for _ in range(3)) + data[at:]
    if op == "deep":
        return data + b"\nz: " + b"[" * 5000 + b"]" * 5000 + b"\n"
    return data


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False)


def classify(call: Callable[[], Any], clean: tuple[type[BaseException], ...],
             names: Callable[[str], bool]) -> str:
    try:
        call()
    except clean as exc:
        return Outcome.CLEAN if names(str(exc)) and "\n" not in str(exc).strip() \
            else Outcome.UNNAMED
    except SystemExit as exc:  # argparse: "argument --x: ..." on stderr, exit 2
        return Outcome.CLEAN if exc.code == 2 else Outcome.TRACEBACK
    except BaseException:
        return Outcome.TRACEBACK
    return Outcome.ACCEPTED


def _clean_errors() -> tuple[type[BaseException], ...]:
    from pixeldrive.capture import CaptureError

    # what pixeldrive.cli.main prints as one line
    return (ValueError, OSError, RuntimeError, ImportError, CaptureError)


# -- targets -------------------------------------------------------------------------------

def config_case(rng: random.Random, tmp: Path) -> str:
    from pixeldrive.agents.registry import PRESETS
    from pixeldrive.config import load_config, preset_path

    name = rng.choice(PRESETS)
    data = mutate(yaml.safe_load(preset_path(name).read_text()), rng)
    path = tmp / f"{name}.yaml"
    path.write_bytes(corrupt_text(_dump(data), rng))
    return classify(lambda: load_config(path), _clean_errors(), lambda m: str(path) in m)


def profile_case(rng: random.Random, tmp: Path) -> str:
    from pixeldrive.games import games_dir, list_games, load_profile

    name = rng.choice(list_games())
    data = mutate(yaml.safe_load((games_dir() / f"{name}.yaml").read_text()), rng)
    path = tmp / f"{name}.yaml"
    path.write_bytes(corrupt_text(_dump(data), rng))
    return classify(lambda: load_profile(path), _clean_errors(), lambda m: str(path) in m)


SET_KEYS = ["replay_memory.mode", "total_steps", "env.source", "env.track_seeds", ".", "",
            "a..b", "env", "strategy.epsilon", "network.width", "x y", "device", "seed"]


def set_case(rng: random.Random, tmp: Path) -> str:
    from pixeldrive.cli.common import set_arg
    from pixeldrive.config import load_config

    key = rng.choice(SET_KEYS)
    raw = rng.choice([json.dumps(rng.choice(ODD_VALUES), default=str), "[1,2", "{a: [",
                      "[" * 3000, "'", "!!python/object:os.system", "&a *b", "x: y: z"])
    item = f"{key}={raw}" if rng.random() < 0.95 else key

    def run() -> None:
        k, v = set_arg(item)
        load_config("dqn", {k: v})
    return classify(run, _clean_errors(), lambda m: "--set" in m or f"override {key}" in m)


def _checkpoint_copy(tmp: Path) -> Path:
    ckpt = tmp / "ckpt"
    if not (ckpt / "weights.safetensors").exists():
        shutil.rmtree(ckpt, ignore_errors=True)
        shutil.copytree(PRETRAINED, ckpt)
    return ckpt


def meta_case(rng: random.Random, tmp: Path) -> str:
    from pixeldrive.saved import load_agent

    ckpt = _checkpoint_copy(tmp)
    meta = json.loads((PRETRAINED / "meta.json").read_text())
    if rng.random() < 0.5:  # the config inside, where most fields are
        meta["config"] = mutate(meta["config"], rng)
    else:
        meta = mutate(meta, rng)
    text = json.dumps(meta, default=str)
    (ckpt / "meta.json").write_bytes(corrupt_text(text, rng))
    return classify(lambda: load_agent(str(ckpt)), _clean_errors(), lambda m: str(ckpt) in m)


def _tiny_dataset(tmp: Path) -> Path:
    import numpy as np

    from pixeldrive.data import DatasetWriter

    root = tmp / "ds"
    if not (root / "manifest.json").exists():
        with DatasetWriter(root, source="fuzz", frame_shape=(8, 8), stack=2) as w:
            w.begin_episode(np.zeros((8, 8), np.uint8))
            for t in range(3):
                w.add_step((0.0, 0.5, 0.0), 1.0, t == 2, False, np.full((8, 8), t, np.uint8))
            w.end_episode()
        (tmp / "manifest.orig").write_bytes((root / "manifest.json").read_bytes())
    return root


def manifest_case(rng: random.Random, tmp: Path) -> str:
    from pixeldrive.data import Dataset

    root = _tiny_dataset(tmp)
    manifest = mutate(json.loads((tmp / "manifest.orig").read_text()), rng)
    text = json.dumps(manifest, default=str)
    path = root / "manifest.json"
    path.write_bytes(corrupt_text(text, rng))
    return classify(lambda: Dataset(root).verify(), _clean_errors(), lambda m: str(root) in m)


CLI_WORDS = {
    "sim": ["--track-seed", "--episodes", "--difficulty", "--camera", "--laps", "--seed"],
    "train": ["--config", "--steps", "--seed", "--device", "--set", "--source", "--resume"],
    "eval": ["--checkpoint", "--episodes", "--track-seeds", "--device", "--threads"],
    "play": ["--checkpoint", "--track-seed", "--device", "--hz", "--threads", "--game"],
    "record": ["--track-seed", "--episodes", "--out", "--disturb", "--controller"],
}
CLI_VALUES = ["-5", "1-x", "abc", "0", "1000-1019", "m3", "oval", "cuda", "foo", "cpu", "1e9",
              "", "-", "--", "=", "x" * 300, "nan", "0-100000000000", "m", ",", "é"]


def cli_case(rng: random.Random, tmp: Path) -> str:
    """Parses a random command line (argument types included) without running the command."""
    from pixeldrive.cli import build_parser

    cmd = rng.choice(list(CLI_WORDS))
    argv = [cmd]
    for _ in range(rng.randint(1, 4)):
        argv.append(rng.choice(CLI_WORDS[cmd]))
        if rng.random() < 0.9:
            argv.append(rng.choice(CLI_VALUES))
    parser = build_parser()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        outcome = classify(lambda: parser.parse_args(argv), (), lambda m: True)
    if outcome == Outcome.CLEAN and "argument" not in err.getvalue():
        return Outcome.UNNAMED  # argparse names the option it rejects: "argument --x: ..."
    return outcome


# quickest first: `benchmarks/fuzz.py` hands the time they leave to the slower ones
TARGETS: dict[str, Callable[[random.Random, Path], str]] = {
    "cli": cli_case, "manifest": manifest_case, "config": config_case, "meta.json": meta_case,
    "profile": profile_case, "set": set_case,
}
