"""IQM and stratified bootstrap intervals, pinned by answers worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from pixeldrive.stats import aggregate, iqm, seed_scores, stratified_bootstrap_ci


def test_iqm_is_the_mean_of_the_middle_half() -> None:
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == 4.5  # (3 + 4 + 5 + 6) / 4
    assert iqm([8, 1, 7, 2, 6, 3, 5, 4]) == 4.5  # order does not matter
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8, 100]) == 5.0  # ⌊9/4⌋ = 2 cut each end: mean of 3..7
    assert iqm([[1, 2], [3, 40]]) == 2.5  # a runs × tasks matrix pools: mean of 2 and 3
    assert iqm([0.3]) == 0.3
    with pytest.raises(ValueError, match="no scores"):
        iqm([])


def test_one_seed_gives_an_interval_of_no_width() -> None:
    assert stratified_bootstrap_ci([[0.7, 0.4]]) == (0.55, 0.55)


def test_two_runs_of_one_task_span_both_values() -> None:
    # resamples of [0, 1]: mean 0 (1/4), 0.5 (1/2), 1 (1/4): the 2.5 % and 97.5 % points are 0, 1
    assert stratified_bootstrap_ci([0.0, 1.0], reps=2000) == (0.0, 1.0)


def test_the_bootstrap_resamples_within_each_task() -> None:
    # task A always 0, task B always 1: every stratified resample holds two of each, mean 0.5;
    # resampling the pooled four values instead would give anything from 0 to 1
    lo, hi = stratified_bootstrap_ci([[0.0, 1.0], [0.0, 1.0]], statistic=np.mean)
    assert lo == hi == 0.5


def test_the_interval_holds_the_point_and_narrows_with_more_seeds() -> None:
    rng = np.random.default_rng(3)
    few, many = rng.normal(0.5, 0.1, (4, 3)), rng.normal(0.5, 0.1, (40, 3))
    lo4, hi4 = stratified_bootstrap_ci(few)
    lo40, hi40 = stratified_bootstrap_ci(many)
    assert lo4 <= iqm(few) <= hi4 and lo40 <= iqm(many) <= hi40
    assert hi40 - lo40 < hi4 - lo4


def rows(group: str, laps: list[bool], speeds: list[float]) -> list[dict]:
    return [{"group": group, "lap_completed": lap, "speed_vs_expert": s}
            for lap, s in zip(laps, speeds, strict=True)]


def test_seed_scores_rate_laps_and_speed_on_lapped_tracks_only() -> None:
    by_seed = {"0": rows("normal", [True, False], [1.0, 2.0]) + rows("hard", [False], [3.0]),
               "1": rows("normal", [True, True], [0.8, 0.9]) + rows("hard", [True], [0.7])}
    laps = seed_scores(by_seed, ["normal", "hard"], "laps")
    np.testing.assert_allclose(laps, [[0.5, 0.0], [1.0, 1.0]])
    speed = seed_scores(by_seed, ["normal", "hard"], "speed")
    np.testing.assert_allclose(speed, [[1.0, np.nan], [0.85, 0.7]])  # 2.0 and 3.0: no lap


def test_aggregate_names_the_worst_seed() -> None:
    by_seed = {"0": rows("normal", [True, False], [1.0, 2.0]) + rows("hard", [False], [3.0]),
               "1": rows("normal", [True, True], [0.8, 0.9]) + rows("hard", [True], [0.7]),
               "2": rows("normal", [False, False], [1.0, 1.0]) + rows("hard", [False], [1.0])}
    out = aggregate(by_seed, ["normal", "hard"], reps=200)
    assert out["seeds"] == 3
    # laps matrix [[.5, 0], [1, 1], [0, 0]]: 6 values, ⌊6/4⌋ = 1 cut each end → mean(0, 0, .5, 1)
    assert out["laps"]["iqm"] == pytest.approx(0.375)
    assert out["laps"]["worst_seed"] == "2" and out["laps"]["worst_seed_mean"] == 0.0
    assert out["laps"]["by_group"]["hard"]["mean"] == pytest.approx(1 / 3)
    lo, hi = out["laps"]["ci95"]
    assert 0.0 <= lo <= 0.375 <= hi <= 1.0
    # seed 2 lapped nothing: it has no speed, and ranks worst
    assert out["speed"]["worst_seed"] == "2" and out["speed"]["worst_seed_mean"] is None
    assert out["speed"]["by_group"]["hard"]["iqm"] == pytest.approx(0.7)
