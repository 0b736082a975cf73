"""A saved agent driven once over every track of a track set (by default the test set), one
group at a time (a group has its own difficulty, so its own env), from the grid, greedy: the
figures of each group and of the whole set, and, with `failures_dir`, where and why each
failed track was lost (`pixeldrive.failures`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .config import TrainConfig
from .envs.factory import make_env
from .evaluate import EVAL_SEED, evaluate, summarize
from .failures import FailureRecorder
from .track_sets import TEST, TrackSet


def evaluate_on_track_set(cfg: TrainConfig, act: Callable[[np.ndarray], Any],
                          track_set: TrackSet = TEST, per_group: int | None = None,
                          failures_dir: Path | None = None,
                          on_episode: Callable[[dict[str, Any]], None] | None = None
                          ) -> dict[str, Any]:
    """Every track of `track_set` (the first `per_group` of each group, for a quick look)
    once. Rows are `evaluate`'s with `group` added; `failures` lists the failure entries."""
    if cfg.env.source != "sim":
        raise ValueError(f"a track set is sim tracks; this agent's env.source is "
                         f"{cfg.env.source!r}")
    if per_group is not None and per_group < 1:
        raise ValueError(f"per_group must be at least 1, got {per_group}")
    rows: list[dict[str, Any]] = []
    failures: list[dict[str, Any]] = []
    for group in track_set.groups:
        tracks = group.tracks()[:per_group]
        env_cfg = cfg.env.model_copy(update={"difficulty": group.difficulty})
        # a state agent sees no picture: its failures' frames are rendered
        render = "rgb_array" if failures_dir is not None and cfg.env.obs_type == "state" else None
        env = make_env(env_cfg, cfg.discrete, cfg.num_max_steps, evaluation=True,
                       track_seeds=tracks, render_mode=render)
        recorder = None if failures_dir is None else FailureRecorder(env, Path(failures_dir))

        def done(_: int, row: dict[str, Any], group=group, recorder=recorder) -> None:
            row["group"] = group.name
            if recorder is not None and (entry := recorder.episode_end(row)) is not None:
                failures.append({**entry, "group": group.name})
            if on_episode is not None:
                on_episode(row)

        try:
            result = evaluate(env, act, len(tracks), tracks, seed=EVAL_SEED,
                              difficulty=group.difficulty, action_repeat=cfg.env.action_repeat,
                              on_episode=done, on_step=recorder.step if recorder else None)
        finally:
            env.close()
        rows += result["per_episode"]
    return {"track_set": track_set.name, "per_group": per_group, **summarize(rows),
            "by_group": {g.name: summarize([r for r in rows if r["group"] == g.name])
                         for g in track_set.groups},
            "per_episode": rows, "failures": failures}
