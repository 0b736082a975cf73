"""A dataset exported to Minari loads back in Minari with the same steps the env produced."""

from __future__ import annotations

import json
from pathlib import Path

import minari
import numpy as np
import pytest
from datahelpers import record_sim

from pixeldrive.cli import main
from pixeldrive.data.minari_export import datasets_root, default_dataset_id, export_minari


def test_minari_loads_the_export_back_step_for_step(tmp_path: Path) -> None:
    recorded = record_sim(tmp_path / "drive", episodes=2, max_steps=30, controller="expert")
    root = tmp_path / "minari"
    assert main(["dataset", "export", str(tmp_path / "drive"), "--format", "minari",
                 "--out", str(root), "--id", "pixeldrive/drive-v0"]) == 0
    with datasets_root(root):
        loaded = minari.load_dataset("pixeldrive/drive-v0")
        assert loaded.total_episodes == 2
        assert loaded.total_steps == sum(len(ep["actions"]) for ep in recorded)
        assert loaded.observation_space.shape == (4, 128, 128)
        assert loaded.spec.env_spec.id == "pixeldrive/Race-v0"  # recover_environment() works
        for got, want in zip(loaded.iterate_episodes(), recorded, strict=True):
            assert np.array_equal(got.observations, np.stack(want["obs"]))  # stored losslessly
            assert np.array_equal(got.actions, np.stack(want["actions"]))
            assert np.allclose(got.rewards, want["rewards"])
            assert list(got.terminations) == want["terminated"]
            assert list(got.truncations) == want["truncated"]
            assert np.allclose(got.infos["speed"], [i["speed"] for i in want["info"]])
        env = loaded.recover_environment()
        assert env.observation_space == loaded.observation_space
        env.close()


def test_an_existing_minari_id_is_refused_not_overwritten(tmp_path: Path) -> None:
    record_sim(tmp_path / "d", episodes=1, max_steps=5)
    export_minari(tmp_path / "d", tmp_path / "m")
    with pytest.raises(FileExistsError, match="pass another --id or --out"):
        export_minari(tmp_path / "d", tmp_path / "m")
    meta = json.loads((tmp_path / "m" / "pixeldrive" / "d-v0" / "data" / "metadata.json").read_text())
    assert meta["total_episodes"] == 1


def test_the_default_id_is_a_valid_minari_id() -> None:
    assert default_dataset_id("/x/my drive.2") == "pixeldrive/my_drive_2-v0"
