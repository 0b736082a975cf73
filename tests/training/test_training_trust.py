"""Nothing read from a checkpoint, a run folder or the command line is trusted: damaged
weights are caught by their SHA-256, a checkpoint cannot make eval import a module, a dead
save's temporary folder goes, a failed start leaves nothing, and every bad input is one line
naming the file, field or option."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_training_checkpoints import short_run

from pixeldrive.checkpoint import CheckpointError, read_meta, remove_stale_temporaries
from pixeldrive.cli import main
from pixeldrive.saved import check_source_trusted, checkpoint_config, load_agent
from pixeldrive.train import Trainer, load_run_config

REPO_ROOT = Path(__file__).resolve().parents[2]
PRETRAINED = REPO_ROOT / "models" / "pretrained"


def flip_tensor_bytes(path: Path, count: int = 16, seed: int = 0) -> None:
    """Overwrite bytes in the tensor data (past the header), which safetensors cannot notice."""
    data = bytearray(path.read_bytes())
    header = 8 + int.from_bytes(data[:8], "little")
    rng = np.random.default_rng(seed)
    for i in rng.integers(header, len(data), count):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def test_flipped_weight_bytes_are_a_checkpoint_error_naming_the_file(run_dir: Path) -> None:
    ckpt = short_run(run_dir, steps=40)
    assert set(read_meta(ckpt)["files"]) == {"weights.safetensors", "optim.safetensors"}
    path = ckpt / "weights.safetensors"
    flip_tensor_bytes(path)
    with pytest.raises(CheckpointError, match="SHA-256") as info:
        load_agent(str(run_dir))
    assert str(path) in str(info.value)


def test_flipped_optimizer_bytes_stop_a_resume(run_dir: Path) -> None:
    ckpt = short_run(run_dir, steps=40)
    flip_tensor_bytes(ckpt / "optim.safetensors")
    cfg = load_run_config(run_dir).model_copy(update={"total_steps": 80})
    with pytest.raises(CheckpointError, match="optim.safetensors"):
        Trainer(cfg, run_dir, resume=True)


def test_eval_of_a_damaged_checkpoint_exits_non_zero(run_dir: Path, capsys) -> None:
    short_run(run_dir, steps=40)
    flip_tensor_bytes(resolve(run_dir) / "weights.safetensors")
    assert main(["eval", "--checkpoint", str(run_dir), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "weights.safetensors" in err and "Traceback" not in err


def resolve(run_dir: Path) -> Path:
    from pixeldrive.checkpoint import resolve_checkpoint

    return resolve_checkpoint(run_dir)


def test_a_checkpoint_without_hashes_loads_with_a_warning(run_dir: Path) -> None:
    ckpt = short_run(run_dir, steps=40)
    meta = read_meta(ckpt)
    del meta["files"]
    (ckpt / "meta.json").write_text(json.dumps(meta))
    with pytest.warns(UserWarning, match="no file hashes"):
        load_agent(str(run_dir))


@pytest.mark.parametrize("name", ["pretrained", "pretrained/d3qn-scratch",
                                  "pretrained/td3-scratch"])
def test_the_shipped_agents_carry_hashes_that_match(name: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checkpoint without hashes warns
        _, _, ckpt = load_agent(name)
    assert "weights.safetensors" in read_meta(ckpt)["files"]


def test_an_export_records_the_hash_of_its_weights(run_dir: Path, tmp_path: Path) -> None:
    from pixeldrive.saved import export_policy

    short_run(run_dir, steps=40)
    _, out = export_policy(str(run_dir), tmp_path / "export")
    flip_tensor_bytes(out / "weights.safetensors")
    with pytest.raises(CheckpointError, match="SHA-256"):
        load_agent(str(out))


# -- what a checkpoint's meta.json may say -----------------------------------------------

def copy_checkpoint(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize(("edit", "field"), [
    (lambda m: m.pop("config"), "config"),
    (lambda m: m.update(n_actions=7), "n_actions"),
    (lambda m: m.update(n_actions="x"), "n_actions"),
    (lambda m: m["config"]["env"]["discrete"].update(steer=5), "n_actions"),
    (lambda m: m.update(obs_shape="big"), "obs_shape"),
])
def test_an_edited_meta_names_meta_json_and_the_field(tmp_path: Path, edit, field) -> None:
    ckpt = copy_checkpoint(PRETRAINED / "d3qn-scratch" / "step-000200000", tmp_path / "c")
    meta = json.loads((ckpt / "meta.json").read_text())
    edit(meta)
    (ckpt / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError) as info:
        load_agent(str(ckpt))
    text = str(info.value)
    assert str(ckpt / "meta.json") in text and f"`{field}`" in text
    assert "random_brake" not in text


def test_meta_json_that_is_not_utf8_names_the_file(tmp_path: Path) -> None:
    ckpt = copy_checkpoint(PRETRAINED / "td3-imitation", tmp_path / "c")
    data = (ckpt / "meta.json").read_bytes()
    (ckpt / "meta.json").write_bytes(data[:40] + b"\xb0\xff" + data[40:])
    with pytest.raises(CheckpointError, match="UTF-8") as info:
        load_agent(str(ckpt))
    assert str(ckpt / "meta.json") in str(info.value)


def test_a_checkpoint_naming_a_module_source_is_refused_without_trust(tmp_path: Path,
                                                                      capsys) -> None:
    # a checkpoint whose env.source would import a module: `eval` must not import it
    ckpt = copy_checkpoint(PRETRAINED / "td3-imitation", tmp_path / "c")
    marker = tmp_path / "imported"
    (tmp_path / "evilmod.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    meta = json.loads((ckpt / "meta.json").read_text())
    meta["config"]["env"]["source"] = "gym:evilmod:Evil-v0"
    (ckpt / "meta.json").write_text(json.dumps(meta))
    sys.path.insert(0, str(tmp_path))
    try:
        for argv in (["eval", "--checkpoint", str(ckpt), "--episodes", "1"],
                     ["play", "--checkpoint", str(ckpt)]):
            assert main(argv) == 2
            err = capsys.readouterr().err
            assert "--trust-source" in err and "evilmod" in err
        assert not marker.exists()
        cfg = checkpoint_config(ckpt, meta)
        check_source_trusted(cfg, ckpt, trusted=True)  # the user's explicit say-so
    finally:
        sys.path.remove(str(tmp_path))


def test_a_plain_gym_id_needs_no_trust(tmp_path: Path) -> None:
    ckpt = copy_checkpoint(PRETRAINED / "td3-imitation", tmp_path / "c")
    meta = json.loads((ckpt / "meta.json").read_text())
    meta["config"]["env"]["source"] = "gym:CarRacing-v3"
    check_source_trusted(checkpoint_config(ckpt, meta), ckpt, trusted=False)


# -- leftovers ---------------------------------------------------------------------------

def test_a_killed_save_leaves_a_folder_the_next_start_removes(run_dir: Path) -> None:
    ckpt = short_run(run_dir, steps=40)
    # a process that has exited: its pid is free, as after a kill during a save
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale = ckpt.parent / f".tmp-step-000000099-{dead}"
    stale.mkdir()
    (stale / "weights.safetensors").write_bytes(b"x" * 1000)
    alive = ckpt.parent / f".tmp-step-000000098-{os.getppid()}"  # a save still running
    alive.mkdir()
    cfg = load_run_config(run_dir).model_copy(update={"total_steps": 41})
    Trainer(cfg, run_dir, resume=True)
    assert not stale.exists() and alive.exists()
    assert remove_stale_temporaries(ckpt.parent) == []


def test_a_run_that_fails_at_once_leaves_nothing_to_delete(tmp_path: Path, capsys) -> None:
    run = tmp_path / "R"
    argv = ["train", "--source", "gym:pixeldrive/Race-v0", "--steps", "50", "--run-dir", str(run)]
    assert main(argv) == 2
    assert not run.exists()
    assert main(argv) == 2  # and the same command can be run again: the same clean error
    err = capsys.readouterr().err
    assert "already holds a run" not in err and "Traceback" not in err


def test_resuming_an_exported_policy_says_it_cannot(capsys) -> None:
    assert main(["train", "--resume", str(PRETRAINED / "td3-imitation")]) == 2
    assert "exported policy" in capsys.readouterr().err


# -- the command line --------------------------------------------------------------------

@pytest.mark.parametrize(("argv", "names"), [
    (["train", "--config", "dqn", "--steps", "1", "--set", "replay_memory.mode=[1,2"],
     "--set replay_memory.mode"),
    (["train", "--set", ".=x", "--steps", "1"], "--set .=x"),
    (["train", "--config", "nosuch"], "--config nosuch"),
    (["train", "--device", "foo", "--steps", "1"], "--device"),
    (["eval", "--checkpoint", "pretrained", "--track-seeds", "abc"], "--track-seeds"),
    (["record", "--track-seed", "1-x", "--out", "x"], "--track-seed"),
    (["sim", "--track-seed", "-5"], "--track-seed"),
])
def test_bad_arguments_are_one_line_naming_the_option(argv, names, capsys) -> None:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage error
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert names in err and "Traceback" not in err and "invalid literal" not in err
    assert "(top level)" not in err and "(name)" not in err


def test_cuda_on_a_cpu_build_names_the_option(capsys) -> None:
    import torch

    if torch.cuda.is_available():
        pytest.skip("this torch has CUDA")  # the check under test is for CPU-only builds
    for cmd in (["train", "--steps", "10"], ["eval", "--checkpoint", "pretrained"],
                ["play", "--checkpoint", "pretrained"]):
        with pytest.raises(SystemExit):
            main([*cmd, "--device", "cuda"])
        err = capsys.readouterr().err
        assert "--device" in err and "cpu" in err and "AssertionError" not in err
