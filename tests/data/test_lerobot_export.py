"""A dataset exported to LeRobot loads back in LeRobot's own `LeRobotDataset` with the frames,
actions, rewards and episode boundaries the env produced."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from datahelpers import record_sim

from pixeldrive.cli import main
from pixeldrive.data.lerobot_export import LEROBOT_VERSION, export_lerobot, lerobot_dataset_class

STACK = [-0.3, -0.2, -0.1, 0.0]  # four frames at 10 fps: the env's observation


@pytest.fixture(autouse=True)
def _datasets_cache(tmp_path: Path, monkeypatch) -> None:
    """`datasets` caches every parquet file it opens: keep that cache in the test's folder."""
    import datasets

    monkeypatch.setattr(datasets.config, "HF_DATASETS_CACHE", tmp_path / "hf-cache")


def _pixels(image) -> np.ndarray:
    """LeRobot's (3, H, W) float image in [0, 1] back to the uint8 it was written from."""
    return np.round(image.numpy() * 255).astype(np.uint8)


def test_lerobot_loads_the_export_back_step_for_step(tmp_path: Path) -> None:
    recorded = record_sim(tmp_path / "drive", episodes=2, max_steps=15, controller="expert")
    assert recorded[0]["truncated"][-1] and recorded[1]["truncated"][-1]
    out = tmp_path / "lerobot"
    assert main(["dataset", "export", str(tmp_path / "drive"), "--format", "lerobot",
                 "--out", str(out), "--id", "pixeldrive/drive"]) == 0
    LeRobotDataset = lerobot_dataset_class()
    loaded = LeRobotDataset("pixeldrive/drive", root=out)
    steps = [len(ep["actions"]) for ep in recorded]
    assert loaded.meta.total_episodes == 2 and loaded.num_frames == sum(steps) == 30
    assert loaded.fps == 10 and loaded.meta.info["codebase_version"] == "v3.0"
    assert list(loaded.meta.episodes["length"]) == steps
    assert list(loaded.meta.episodes["dataset_from_index"]) == [0, steps[0]]
    row = 0
    for e, want in enumerate(recorded):
        for t in range(len(want["actions"])):
            got = loaded[row]
            assert (got["episode_index"].item(), got["frame_index"].item()) == (e, t)
            assert got["timestamp"].item() == pytest.approx(t / 10)
            frame = want["obs"][t][-1]  # the newest frame of the env's stack, losslessly
            assert np.array_equal(_pixels(got["observation.image"]), np.stack([frame] * 3))
            assert np.array_equal(got["action"].numpy(), want["actions"][t])
            assert got["next.reward"].item() == np.float32(want["rewards"][t])
            assert got["next.terminated"].item() == want["terminated"][t]
            assert got["next.truncated"].item() == want["truncated"][t]
            assert got["next.done"].item() == (want["terminated"][t] or want["truncated"][t])
            assert got["task"] == "drive"
            row += 1


def test_lerobot_stacks_the_frames_as_the_env_did(tmp_path: Path) -> None:
    """LeRobot's delta_timestamps rebuild each step's observation, the first frame of the
    episode repeated before it as at reset: episode boundaries in the wrong place show here."""
    recorded = record_sim(tmp_path / "d", episodes=2, max_steps=8, controller="expert")
    export_lerobot(tmp_path / "d", tmp_path / "lr", "pixeldrive/d")
    LeRobotDataset = lerobot_dataset_class()
    loaded = LeRobotDataset("pixeldrive/d", root=tmp_path / "lr",
                            delta_timestamps={"observation.image": STACK})
    rows = [(e, t) for e, ep in enumerate(recorded) for t in range(len(ep["actions"]))]
    assert len(loaded) == len(rows)
    for i, (e, t) in enumerate(rows):
        got = loaded[i]
        stack = _pixels(got["observation.image"])  # (4, 3, H, W)
        assert np.array_equal(stack[:, 0], recorded[e]["obs"][t]), (e, t)
        assert got["observation.image_is_pad"].tolist() == [k > t for k in (3, 2, 1, 0)]


def test_an_existing_folder_is_refused_not_overwritten(tmp_path: Path) -> None:
    record_sim(tmp_path / "d", episodes=1, max_steps=5)
    export_lerobot(tmp_path / "d", tmp_path / "lr")
    info = (tmp_path / "lr" / "meta" / "info.json").read_text()
    with pytest.raises(FileExistsError, match="pass another --out"):
        export_lerobot(tmp_path / "d", tmp_path / "lr")
    assert (tmp_path / "lr" / "meta" / "info.json").read_text() == info
    assert json.loads(info)["total_frames"] == 5


def test_without_lerobot_the_export_says_how_to_install_it(tmp_path: Path, monkeypatch,
                                                          capsys) -> None:
    record_sim(tmp_path / "d", episodes=1, max_steps=3)
    for name in [m for m in sys.modules if m.split(".")[0] == "lerobot"]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "lerobot", None)  # import lerobot raises ImportError
    assert main(["dataset", "export", str(tmp_path / "d"), "--format", "lerobot",
                 "--out", str(tmp_path / "lr")]) == 2
    printed = capsys.readouterr()
    said = " ".join((printed.out + printed.err).split())
    assert "--format lerobot needs the lerobot package" in said
    assert f"pip install --no-deps lerobot=={LEROBOT_VERSION}" in said
    assert not (tmp_path / "lr").exists()
