"""Every attribute of an episode file is covered: a SHA-256 over all of them, and what can be
worked out again from the columns is (`total_reward`, `steps`, `episode`); a manifest field
that is not what it must be is one error naming the file and the field."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from pixeldrive.cli import main
from pixeldrive.data import Dataset, DatasetError


def edit_attr(path: Path, name: str, value, group: str | None = None) -> None:
    with h5py.File(path, "r+") as f:
        (f[group] if group else f).attrs[name] = value


def problems_after(path: Path) -> list[str]:
    return Dataset(path).verify().problems


def test_a_fresh_dataset_verifies_clean(sim_dataset) -> None:
    path, _ = sim_dataset
    report = Dataset(path).verify()
    assert report.ok and report.clean == report.episodes == 3


def test_an_edited_total_reward_fails_verify(sim_dataset, capsys) -> None:
    path, _ = sim_dataset
    bad = Dataset(path).paths[1]
    with h5py.File(bad, "r") as f:
        rewards_sum = float(np.sum(f["rewards"][()]))
        recorded = float(f.attrs["total_reward"])
    assert recorded == pytest.approx(rewards_sum)
    edit_attr(bad, "total_reward", recorded + 1.0)
    problems = problems_after(path)
    assert any("total_reward" in p and str(bad) in p for p in problems)
    assert any("SHA-256" in p for p in problems)
    assert main(["dataset", "verify", str(path)]) != 0
    assert "2 of 3 episodes read cleanly" in capsys.readouterr().err


def test_one_character_of_the_meta_json_fails_verify(sim_dataset) -> None:
    path, _ = sim_dataset
    bad = Dataset(path).paths[0]
    with h5py.File(bad, "r") as f:
        meta = f.attrs["meta"]
    meta = meta.decode() if isinstance(meta, bytes) else meta
    i = next(k for k, c in enumerate(meta) if c.isdigit() or c.isalpha())
    edited = meta[:i] + ("x" if meta[i] != "x" else "y") + meta[i + 1:]
    edit_attr(bad, "meta", edited)
    assert any(str(bad) in p and "SHA-256" in p for p in problems_after(path))


@pytest.mark.parametrize(("name", "value", "group"), [
    ("steps", 3, None), ("episode", 7, None), ("keys", "[\"a\"", "infos"),
    ("changes", "{}", "infos"), ("created", "2001-01-01T00:00:00Z", None)])
def test_every_attribute_is_covered(sim_dataset, name, value, group) -> None:
    path, _ = sim_dataset
    bad = Dataset(path).paths[2]
    edit_attr(bad, name, value, group)
    problems = problems_after(path)
    assert problems and all(str(bad) in p for p in problems)


def test_a_consistent_edit_without_the_digest_is_still_checked_against_the_columns(
        sim_dataset) -> None:
    # a file from before attributes were checksummed: what can be recomputed still is
    path, _ = sim_dataset
    bad = Dataset(path).paths[0]
    with h5py.File(bad, "r+") as f:
        del f.attrs["attrs_sha256"]
    assert Dataset(path).verify().ok
    edit_attr(bad, "total_reward", 123.0)
    assert any("total_reward" in p for p in problems_after(path))


@pytest.mark.parametrize(("field", "value"), [
    ("stack", "x"), ("height", -3), ("width", None), ("stack", True)])
def test_a_bad_manifest_field_names_the_file_and_the_field(sim_dataset, field, value,
                                                          capsys) -> None:
    path, _ = sim_dataset
    manifest = json.loads((path / "manifest.json").read_text())
    manifest["frames"][field] = value
    (path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(DatasetError) as info:
        Dataset(path)
    assert str(path / "manifest.json") in str(info.value)
    assert f"frames.{field}" in str(info.value)
    assert main(["dataset", "verify", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"frames.{field}" in err and "invalid literal" not in err


def test_a_manifest_height_edit_is_not_reported_as_clean_episodes(sim_dataset, capsys) -> None:
    path, _ = sim_dataset
    manifest = json.loads((path / "manifest.json").read_text())
    manifest["frames"]["height"] += 4
    (path / "manifest.json").write_text(json.dumps(manifest))
    assert main(["dataset", "verify", str(path)]) != 0
    err = capsys.readouterr().err
    assert "0 of 3 episodes read cleanly" in err and "manifest.json" in err
