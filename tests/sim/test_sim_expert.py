import numpy as np
import pytest

from pixeldrive.envs.race import RaceEnv
from pixeldrive.sim import (
    CarParams,
    Expert,
    RaceSim,
    expert_lap,
    generate_track,
    get_track,
    named_track,
)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 11])
def test_expert_completes_normal_laps_without_leaving_the_road(seed):
    r = expert_lap(generate_track(seed, "normal"))
    assert r["completed"], r
    assert r["max_abs_track_pos"] < 0.8
    assert 30 < r["lap_time"] < 150


@pytest.mark.parametrize("name", ["circle", "oval", "classic"])
def test_expert_drives_named_tracks(name):
    assert expert_lap(named_track(name))["completed"]


def test_expert_brakes_hard_for_tight_corners():
    tr = generate_track(0, "normal")
    sim = RaceSim(tr)
    ex = Expert(tr)
    speed_at = np.zeros(tr.n)
    braked = 0.0
    while sim.laps < 1 and sim.time < 300:
        steer, accel, brake = ex.act(sim)
        braked = max(braked, brake)
        sim.step(steer, accel, brake)
        speed_at[sim._index] = sim.car.speed
    tightest = int(np.abs(tr.curvature).argmax())
    window = [(tightest + k) % tr.n for k in range(-5, 6)]
    corner_speed = speed_at[window][speed_at[window] > 0].min()
    straight_speed = np.percentile(speed_at[speed_at > 0], 95)
    assert corner_speed < 0.5 * straight_speed
    assert braked > 0.5


def test_car_understeers_when_too_fast_for_a_corner():
    p = CarParams()
    tr = named_track("circle")
    fast = RaceSim(tr, p)
    fast.reset(speed=40.0)
    for _ in range(20):
        fast.step(-0.3, 1.0, 0.0)  # left, more than this R = 100 m circle needs: past the grip
    assert fast.car.sliding
    assert fast.track_pos < -1.0  # ran wide (outwards, to the right of a left-hand circle)


def test_the_expert_laps_a_mirrored_track_as_it_laps_the_original():
    lap, mirrored = expert_lap(get_track(1001)), expert_lap(get_track("m1001"))
    assert lap["completed"] and mirrored["completed"]
    assert mirrored["lap_time"] == pytest.approx(lap["lap_time"], rel=0.01)


def test_the_env_on_a_mirrored_track_is_the_original_mirrored_step_by_step():
    runs = []
    for track in (1001, "m1001"):
        env = RaceEnv(track_seed=track)
        env.reset(seed=0)
        expert = Expert(env.sim.track, env.sim.params)
        rows = []
        for _ in range(80):  # through the first corner, 75 m from the grid
            action = expert.act(env.sim)
            _, reward, _, _, info = env.step(list(action))
            rows.append((action[0], reward, info["laps_done"], info["track_pos"], info["track_seed"]))
        runs.append(rows)
    assert min(r[0] for r in runs[0]) < -0.3  # steer −1 is full left: it took a left corner
    for (steer, reward, laps, pos, seed), (m_steer, m_reward, m_laps, m_pos, m_seed) in zip(
            *runs, strict=True):
        assert (seed, m_seed) == (1001, "m1001")
        assert m_steer == pytest.approx(-steer, abs=1e-6)
        assert (m_reward, m_laps) == pytest.approx((reward, laps), abs=1e-6)
        assert m_pos == pytest.approx(-pos, abs=1e-6)


def test_evaluate_reports_each_direction_when_tracks_run_both_ways():
    from pixeldrive.evaluate import evaluate, summarize

    env = RaceEnv(track_seed=0, max_steps=25)
    act = lambda obs: [0.2, 1.0, 0.0]  # noqa: E731 - a gentle right from the grid
    result = evaluate(env, act, 3, track_seeds=[1001, "m1001", 1002])
    assert [r["track_seed"] for r in result["per_episode"]] == [1001, "m1001", 1002]
    parts = result["by_direction"]
    rows = result["per_episode"]
    assert parts["as_generated"] == summarize([rows[0], rows[2]])
    assert parts["mirrored"] == summarize([rows[1]])
    # 25 steps from the grid stay on the start straight, which a mirror image leaves as it was
    assert parts["mirrored"]["mean_progress"] == pytest.approx(rows[0]["progress"])
    assert "by_direction" not in evaluate(env, act, 2, track_seeds=[1001, 1002])
