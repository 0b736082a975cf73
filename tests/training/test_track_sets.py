"""The training, validation and test tracks stay apart, and `best` is chosen on validation."""

from __future__ import annotations

from pathlib import Path

import pytest
from training_testlib import make_config

import pixeldrive.train as train_module
from pixeldrive.agents.registry import PRESETS
from pixeldrive.config import ConfigError, load_config
from pixeldrive.evaluate import summarize
from pixeldrive.track_sets import TEST, TRAINING, VALIDATION, base_seeds, tracks_in_test_set
from pixeldrive.train import Trainer


def test_the_three_sets_share_no_generator_seed() -> None:
    train, val, test = TRAINING.base_seeds(), VALIDATION.base_seeds(), TEST.base_seeds()
    assert train and val and test
    assert not train & val and not train & test and not val & test
    assert base_seeds(["m7020", 7000, "oval", "7041"]) == {7000, 7020, 7041}


def test_the_test_set_holds_20_normal_20_mirrored_10_hard_tracks() -> None:
    groups = {g.name: g for g in TEST.groups}
    assert [len(groups[n].tracks()) for n in ("normal", "mirrored", "hard")] == [20, 20, 10]
    assert all(str(t).startswith("m") for t in groups["mirrored"].tracks())
    assert [g.difficulty for g in TEST.groups] == ["normal", "normal", "hard"]
    assert len(TEST.tracks()) >= 50


def test_training_is_half_mirrored() -> None:
    tracks = TRAINING.tracks()
    assert sum(str(t).startswith("m") for t in tracks) * 2 == len(tracks)


@pytest.mark.parametrize("preset", PRESETS)
def test_every_preset_trains_on_training_and_chooses_best_on_validation(preset: str) -> None:
    cfg = load_config(preset)
    if cfg.env.source != "sim" or cfg.evaluation_samples == 0:
        # a gym env's or a screen game's preset: no sim tracks to train or choose best on
        assert cfg.env.source != "sim" or cfg.total_steps == 0, preset
        return
    assert cfg.env.track_seeds == TRAINING.seeds
    assert cfg.env.eval_track_seeds == VALIDATION.seeds
    # one evaluation drives every validation track once
    assert cfg.evaluation_samples == len(VALIDATION.tracks())


@pytest.mark.parametrize("field", ["env.track_seeds", "env.eval_track_seeds"])
def test_a_config_naming_a_test_track_is_refused(field: str) -> None:
    with pytest.raises(ConfigError, match="test set .*7025"):
        load_config("td3", {field: "0-9,m7025"})


def _sim_config(**overrides):
    return make_config("dqn", **{"env": {"source": "sim", "track_seeds": "oval", "size": 56,
                                          "stack": 2, "discrete": {"steer": 3, "accel": 1,
                                                                   "brake": 1}},
                                 "total_steps": 60, "start_training_at": 20, "eval_interval": 20,
                                 "evaluation_samples": 3, **overrides})


def test_best_is_chosen_on_validation_tracks_only(tmp_path: Path, monkeypatch) -> None:
    driven: list[list] = []
    score = iter([0.2, 0.9, 0.5, 0.1])

    def spy(env, act, episodes, track_seeds=None, **kwargs):
        driven.append(list(track_seeds))
        lap = next(score)
        rows = [{"return": lap, "progress": lap, "lap_completed": lap, "mean_speed": 10.0,
                 "off_track": False}]
        return {**summarize(rows), "per_episode": rows}

    monkeypatch.setattr(train_module, "evaluate", spy)
    trainer = Trainer(_sim_config(), tmp_path / "run")
    trainer.train()
    assert len(driven) == 3  # at 20, 40 and 60 steps
    assert all(seeds == VALIDATION.tracks() for seeds in driven)
    assert not any(tracks_in_test_set(seeds) for seeds in driven)
    assert (tmp_path / "run" / "checkpoints" / "best").read_text().strip() == "step-000000040"


def test_an_evaluation_that_would_rank_best_on_test_tracks_is_refused(tmp_path: Path,
                                                                      monkeypatch) -> None:
    monkeypatch.setattr(train_module, "evaluate", lambda *a, **k: pytest.fail("it drove"))
    trainer = Trainer(_sim_config(), tmp_path / "run")
    trainer.eval_seeds = TEST.tracks()  # as a subclass swapping its evaluation tracks would
    with pytest.raises(ValueError, match="test set"):
        trainer.run_eval()
