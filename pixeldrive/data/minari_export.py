"""A pixeldrive dataset as a Minari dataset, written by Minari itself.

Each episode becomes one `minari.data_collector.EpisodeBuffer` (observations: the n + 1 stacked
observations the env returned, Race-v0's `(4, 128, 128)` uint8; actions `(n, 3)` float32;
rewards, terminations, truncations; the numeric info fields, n + 1 rows each; the episode's
seed) and `minari.create_dataset_from_buffers` writes them, stored losslessly (no JPEG).
Minari keeps each step's full stack uncompressed, four times the frames of our own format,
gzip aside: a 10,000-step dataset takes about 650 MB.
"""

from __future__ import annotations

import json
import os
import re
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from .format import read_manifest, stack_indices
from .reader import Dataset


def _minari():
    try:
        import minari
        from minari.data_collector import EpisodeBuffer
    except ImportError as exc:
        raise ImportError("--format minari needs the minari package: pip install "
                          "'pixeldrive[minari]'") from exc
    return minari, EpisodeBuffer


@contextmanager
def datasets_root(root: str | Path | None) -> Iterator[None]:
    """Minari finds its datasets under $MINARI_DATASETS_PATH (else ~/.minari/datasets): point it
    at `root` for the duration, and back."""
    if root is None:
        yield
        return
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(root).resolve())
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def dataset_name(dataset_dir: str | Path) -> str:
    """The folder's name reduced to what a Minari id and a Hub repo name allow."""
    return re.sub(r"[^A-Za-z0-9_]+", "_", Path(dataset_dir).resolve().name).strip("_") or "data"


def default_dataset_id(dataset_dir: str | Path) -> str:
    """`pixeldrive/<folder name>-v0`."""
    return f"pixeldrive/{dataset_name(dataset_dir)}-v0"


def _spaces(manifest: dict[str, Any]) -> tuple[spaces.Box, spaces.Box]:
    o, a = manifest["observation_space"], manifest["actions"]
    obs = spaces.Box(0, 255, tuple(o["shape"]), np.uint8)
    act = spaces.Box(np.asarray(a["low"], np.float32), np.asarray(a["high"], np.float32))
    return obs, act


def _env_spec(manifest: dict[str, Any]):
    """The recording env's gymnasium spec, where it is a registered env (Race-v0): Minari's
    `recover_environment()` rebuilds it. None otherwise (a screen or an imported drive). The
    wrappers it was recorded through are left out: the dataset holds the env's own
    observations and continuous controls, whatever a wrapper made of them."""
    import gymnasium as gym

    spec = manifest.get("env_spec")
    if not spec or spec.get("id") not in gym.registry:
        return None
    spec = {**spec, "additional_wrappers": []}
    try:
        return gym.envs.registration.EnvSpec.from_json(json.dumps(spec))
    except (TypeError, ValueError, KeyError, gym.error.Error):
        return None


def export_minari(dataset_dir: str | Path, out: str | Path | None = None,
                  dataset_id: str | None = None, description: str | None = None,
                  on_episode: Callable[[int, int], None] | None = None):
    """Write the dataset at `dataset_dir` as Minari dataset `dataset_id` (default
    `default_dataset_id`) under the Minari root `out` (default Minari's own); returns the
    `MinariDataset`. `on_episode(done, total)` after each episode read."""
    minari, EpisodeBuffer = _minari()
    manifest = read_manifest(Path(dataset_dir))
    stack = int(manifest["observation_space"]["shape"][0])
    obs_space, act_space = _spaces(manifest)
    data = Dataset(dataset_dir)
    if not len(data):
        raise ValueError(f"{dataset_dir} holds no finished episode: nothing to export")
    buffers = []
    for done, ep in enumerate(data, start=1):
        idx = stack_indices(len(ep.frames), stack)
        buffers.append(EpisodeBuffer(
            id=done - 1, seed=ep.seed, observations=ep.frames[idx],
            actions=ep.actions.astype(np.float32), rewards=ep.rewards.tolist(),
            terminations=ep.terminations.tolist(), truncations=ep.truncations.tolist(),
            infos={k: v for k, v in ep.info_columns.items()}))
        if on_episode is not None:
            on_episode(done, len(data))
    dataset_id = dataset_id or default_dataset_id(dataset_dir)
    with datasets_root(out), warnings.catch_warnings():
        # Minari urges an author, an e-mail and a code link for every dataset: a local export
        # has none to give
        warnings.filterwarnings("ignore", category=UserWarning, module="minari")
        if dataset_id in minari.list_local_datasets():
            raise FileExistsError(f"a Minari dataset {dataset_id!r} exists already under "
                                  f"{out or 'the Minari root'}: pass another --id or --out")
        return minari.create_dataset_from_buffers(
            dataset_id, buffers, env=_env_spec(manifest), observation_space=obs_space,
            action_space=act_space, algorithm_name=manifest.get("controller") or "pixeldrive",
            description=description or f"pixeldrive dataset {Path(dataset_dir).name}, source "
            f"{manifest.get('source')}: {stack} stacked gray frames per observation",
            jpeg_encoding=False)
