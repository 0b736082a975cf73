"""A pixeldrive dataset as a LeRobot dataset (LeRobotDataset v3.0), written by LeRobot itself.

LeRobot keeps one row per frame, the frame paired with the action taken on it: an episode of
n steps becomes n rows (`observation.image` = frame t, `action`, `next.reward`, `next.done`,
`next.terminated`, `next.truncated`), so the frame after the last step, which no action
follows, is left out. `LeRobotDataset.create` / `add_frame` / `save_episode` write them:
frames as PNG images inside the parquet files (lossless, no video to decode), `meta/info.json`,
`meta/stats.json`, `meta/tasks.parquet` and the episode table. The gray frames are stored as
three equal RGB channels: LeRobot's image writer, its stats and its policies take 3 channels.
Stacks are rebuilt by LeRobot's own `delta_timestamps` (it repeats the first frame of an
episode before it, as our env does at reset).
"""

from __future__ import annotations

import shutil
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .format import read_manifest
from .minari_export import dataset_name
from .reader import Dataset

LEROBOT_VERSION = "0.4.4"  # the newest LeRobot for Python 3.11 (0.5 needs 3.12)
#: How LeRobot is installed beside our torch: its own requirements pin an older torch.
LEROBOT_INSTALL = (f"pip install 'pixeldrive[lerobot]' torchvision==0.28.0 && pip install "
                   f"--no-deps lerobot=={LEROBOT_VERSION} (torchvision 0.28.0 is the one built "
                   "for torch 2.13: take the one for yours)")
TASK = "drive"  # LeRobot files every frame under a task, a prompt in words
IMAGE = "observation.image"
#: The per-step columns, each LeRobot feature with its dtype, scalar ones of shape (1,).
STEP_FEATURES = {"next.reward": "float32", "next.done": "bool", "next.terminated": "bool",
                 "next.truncated": "bool"}


def _import_torchvision() -> None:
    """PyPI's torchvision wheels are built against CUDA torch: beside a CPU torch their C ops
    do not load, and torchvision (0.28) then fails at import, registering fake kernels for two
    of those ops (nms, qnms) without checking that they exist. Declaring the two ops first lets
    the rest import; LeRobot's datasets use only its transforms, which never call them."""
    import torch

    try:
        import torchvision  # noqa: F401
        return
    except RuntimeError as exc:
        if "torchvision::" not in str(exc):
            raise
    for name in [m for m in sys.modules if m.split(".")[0] == "torchvision"]:
        del sys.modules[name]
    for op in ("nms", "qnms"):
        torch.library.define(f"torchvision::{op}",
                             "(Tensor dets, Tensor scores, float iou_threshold) -> Tensor")
    import torchvision  # noqa: F401, F811


def lerobot_dataset_class() -> type:
    """LeRobot's own `LeRobotDataset`, imported so that it also imports beside a CPU torch."""
    try:
        _import_torchvision()
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
    except (ImportError, RuntimeError) as exc:
        raise ImportError(f"--format lerobot needs the lerobot package ({exc}): "
                          f"{LEROBOT_INSTALL}") from exc
    return LeRobotDataset


def default_repo_id(dataset_dir: str | Path) -> str:
    """`pixeldrive/<folder name>`."""
    return f"pixeldrive/{dataset_name(dataset_dir)}"


def lerobot_features(manifest: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The LeRobot features of a pixeldrive dataset: its frames, actions and step columns."""
    h, w = manifest["frames"]["height"], manifest["frames"]["width"]
    names = list(manifest["actions"]["names"])
    return {IMAGE: {"dtype": "image", "shape": (h, w, 3), "names": ["height", "width", "channels"]},
            "action": {"dtype": "float32", "shape": (len(names),), "names": names},
            **{key: {"dtype": dtype, "shape": (1,), "names": None}
               for key, dtype in STEP_FEATURES.items()}}


def _step_columns(ep) -> dict[str, np.ndarray]:
    return {"next.reward": ep.rewards.astype(np.float32),
            "next.done": ep.terminations | ep.truncations,
            "next.terminated": ep.terminations, "next.truncated": ep.truncations}


def export_lerobot(dataset_dir: str | Path, out: str | Path | None = None,
                   repo_id: str | None = None, fps: int = 10,
                   on_episode: Callable[[int, int], None] | None = None):
    """Write the dataset at `dataset_dir` as LeRobot dataset `repo_id` (default
    `default_repo_id`) in the folder `out` (default LeRobot's, $HF_LEROBOT_HOME/<repo_id>), at
    `fps` frames a second (the sim's and the game loop's 10); returns the `LeRobotDataset`.
    `on_episode(done, total)` after each episode written."""
    LeRobotDataset = lerobot_dataset_class()
    import datasets
    from lerobot.utils.constants import HF_LEROBOT_HOME

    manifest = read_manifest(Path(dataset_dir))
    data = Dataset(dataset_dir)
    if not len(data):
        raise ValueError(f"{dataset_dir} holds no finished episode: nothing to export")
    if int(fps) != fps or fps < 1:
        raise ValueError(f"--fps must be a whole number of frames a second, got {fps}")
    repo_id = repo_id or default_repo_id(dataset_dir)
    root = Path(out) if out is not None else HF_LEROBOT_HOME / repo_id
    if root.exists():
        raise FileExistsError(f"{root} exists already: pass another --out (LeRobot writes a "
                              "new folder)")
    progress_bars = datasets.is_progress_bar_enabled()
    datasets.disable_progress_bars()  # one bar per episode written, over our own
    try:
        with warnings.catch_warnings():
            # LeRobot's stats count booleans as uint8 and say so, once per column and episode
            warnings.filterwarnings("ignore", category=RuntimeWarning, module="lerobot")
            return _write(LeRobotDataset, data, manifest, root, repo_id, int(fps), on_episode)
    except BaseException:
        shutil.rmtree(root, ignore_errors=True)  # a half-written export is no dataset
        raise
    finally:
        if progress_bars:
            datasets.enable_progress_bars()


def _write(LeRobotDataset: type, data: Dataset, manifest: dict[str, Any], root: Path,
           repo_id: str, fps: int, on_episode: Callable[[int, int], None] | None):
    out = LeRobotDataset.create(repo_id, fps=fps, features=lerobot_features(manifest), root=root,
                                robot_type=f"pixeldrive-{manifest.get('source')}",
                                use_videos=False, video_backend="pyav")
    for done, ep in enumerate(data, start=1):
        columns = _step_columns(ep)
        for t in range(ep.steps):
            out.add_frame({IMAGE: np.repeat(ep.frames[t][:, :, None], 3, axis=2),
                           "action": ep.actions[t].astype(np.float32),
                           **{key: col[t: t + 1] for key, col in columns.items()},
                           "task": TASK})
        # add_frame takes a (1,) array for a scalar feature, and `datasets` then calls float()
        # on each, which numpy 2 refuses for arrays: hand it the scalars themselves
        for key, col in columns.items():
            out.episode_buffer[key] = col.tolist()
        out.save_episode()
        if on_episode is not None:
            on_episode(done, len(data))
    out.finalize()
    images = root / "images"  # LeRobot's scratch folder of PNGs, emptied once embedded
    if images.is_dir() and not any(p.is_file() for p in images.rglob("*")):
        shutil.rmtree(images)
    return out
