import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.utils.env_checker import check_env

import pixeldrive  # noqa: F401  (registers the envs)
from pixeldrive.envs import Discretize1053, DiscretizeControls, RaceEnv
from pixeldrive.sim import Expert


def test_registered_and_passes_env_checker():
    env = gym.make("pixeldrive/Race-v0", track_seed="oval")
    check_env(env.unwrapped, skip_render_check=True)
    check_env(RaceEnv(track_seed="oval", render_mode="rgb_array"))
    obs, info = env.reset(seed=1)
    assert obs.shape == (4, 128, 128) and obs.dtype == np.uint8
    assert env.observation_space.contains(obs)
    for key in ("speed", "angle", "track_pos", "progress", "lap", "off_track"):
        assert key in info
    assert env.action_space.shape == (3,)
    np.testing.assert_array_equal(env.action_space.low, [-1, 0, 0])


def test_reset_repeats_the_first_frame_and_step_shifts_the_stack():
    env = RaceEnv(track_seed="oval")
    obs, _ = env.reset(seed=0)
    for k in range(1, 4):
        np.testing.assert_array_equal(obs[0], obs[k])
    obs2, *_ = env.step(np.array([0.0, 1.0, 0.0]))
    for _ in range(3):
        obs2, *_ = env.step(np.array([0.0, 1.0, 0.0]))
    obs3, *_ = env.step(np.array([0.0, 1.0, 0.0]))
    np.testing.assert_array_equal(obs3[:3], obs2[1:])
    assert not np.array_equal(obs3[3], obs3[2])  # the car moved


def _rollout(seed):
    env = RaceEnv(track_seed=[0, 1, 2], start="random")
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    frames, infos = [obs], [info]
    for _ in range(60):
        obs, r, term, trunc, info = env.step(rng.uniform([-1, 0, 0], [1, 1, 1]))
        frames.append(obs)
        infos.append((info, r))
        if term or trunc:
            obs, info = env.reset()
    return np.stack(frames), infos


def test_same_seed_and_actions_give_bit_identical_frames_and_info():
    a_frames, a_info = _rollout(7)
    b_frames, b_info = _rollout(7)
    np.testing.assert_array_equal(a_frames, b_frames)
    assert a_info == b_info
    c_frames, _ = _rollout(8)
    assert not np.array_equal(a_frames, c_frames)


@pytest.mark.parametrize("kwargs,name", [
    ({"size": 0}, "size"), ({"size": -4}, "size"), ({"camera": "fisheye"}, "camera"),
    ({"stack": 0}, "stack"), ({"obs_type": "lidar"}, "obs_type"),
    ({"difficulty": "insane"}, "difficulty"), ({"action_repeat": 0}, "action_repeat"),
    ({"reward": "fun"}, "reward"), ({"track_seed": []}, "track_seed"),
    ({"render_mode": "human"}, "render_mode"),
])
def test_bad_kwargs_fail_at_construction_naming_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        RaceEnv(**kwargs)


def test_nan_actions_raise_and_out_of_range_actions_are_clipped():
    env = RaceEnv(track_seed="oval")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([np.nan, 0, 0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.array([0.0, 1.0]))
    a = RaceEnv(track_seed="oval")
    b = RaceEnv(track_seed="oval")
    a.reset(seed=0)
    b.reset(seed=0)
    oa = a.step(np.array([5.0, 3.0, -2.0]))[0]
    ob = b.step(np.array([1.0, 1.0, 0.0]))[0]
    np.testing.assert_array_equal(oa, ob)


def test_stuck_terminates_after_exactly_n_slow_steps_with_the_penalty():
    env = RaceEnv(track_seed="oval", stuck_steps=17, stuck_penalty=7.0)
    env.reset(seed=0)
    for k in range(1, 18):
        _, r, term, trunc, info = env.step(np.zeros(3))
        assert term == (k == 17), k
        assert r == (-7.0 if k == 17 else 0.0)
    assert info["termination"] == "stuck"


def test_leaving_the_road_terminates_with_the_penalty():
    env = RaceEnv(track_seed="oval", offroad_penalty=20.0)
    env.reset(seed=0)
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.array([1.0, 1.0, 0.0]))
        if term:
            break
    assert info["termination"] == "off_track" and info["off_track"]
    assert r == -20.0


def test_offroad_grace_lets_the_car_come_back():
    env = RaceEnv(track_seed="oval", offroad_grace=1000)
    env.reset(seed=0)
    seen_off = False
    for _ in range(100):
        _, _, term, _, info = env.step(np.array([1.0, 1.0, 0.0]))
        seen_off |= info["off_track"]
        assert not term or info["termination"] != "off_track"
    assert seen_off


def test_expert_lap_terminates_with_laps_and_truncation_at_max_steps():
    env = RaceEnv(track_seed="oval")
    env.reset(seed=0)
    ex = Expert(env.sim.track)
    total = 0.0
    while True:
        _, r, term, trunc, info = env.step(ex.act(env.sim))
        total += r
        if term or trunc:
            break
    assert info["termination"] == "laps" and info["lap"] == 1 and len(info["lap_times"]) == 1
    assert total > 0
    short = RaceEnv(track_seed="oval", max_steps=5)
    short.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, info = short.step(np.array([0.0, 1.0, 0.0]))
    assert trunc and not term and info["termination"] == "time_limit"


def test_state_observation_has_range_finders():
    env = RaceEnv(track_seed="oval", obs_type="state")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (24,) and obs.dtype == np.float32
    ranges = obs[5:] * 200.0
    # on the centre line of a straight, the sideways rays hit the edges 5 m away
    assert ranges[0] == pytest.approx(5.0, abs=1.0) and ranges[-1] == pytest.approx(5.0, abs=1.0)
    assert ranges[9] > 50  # straight ahead is open road
    check_env(env)


def test_rgb_render_and_torcs_reward_sign():
    env = RaceEnv(track_seed="oval", render_mode="rgb_array", render_size=(200, 150))
    env.reset(seed=0)
    assert env.render().shape == (150, 200, 3)
    for _ in range(10):
        _, r, *_ = env.step(np.array([0.0, 1.0, 0.0]))
    assert r > 0


def test_discretize_1053_round_trip_and_documented_order():
    env = Discretize1053(RaceEnv(track_seed="oval"))
    assert env.action_space.n == 1053
    np.testing.assert_array_equal(env.action(0), [-1, 0, 0])
    np.testing.assert_array_equal(env.action(1052), [1, 1, 1])
    np.testing.assert_allclose(env.action(1), [-1, 0, 0.125])  # brake varies fastest
    np.testing.assert_allclose(env.action(9), [-1, 0.125, 0])
    np.testing.assert_allclose(env.action(81), [-1 + 2 / 12, 0, 0])
    for i in range(1053):
        assert env.index_of(env.action(i)) == i
    assert env.index_of([0.01, 0.97, 0.02]) == (6 * 9 + 8) * 9 + 0
    with pytest.raises(ValueError, match="discrete action"):
        env.action(1053)
    env.reset(seed=0)
    env.step(6 * 81 + 8 * 9)
    small = DiscretizeControls(RaceEnv(track_seed="oval"), 5, 2, 1)
    assert small.action_space.n == 10


def test_steer_minus_one_turns_left_and_plus_one_right():
    for steer, sign in ((-1.0, 1.0), (1.0, -1.0)):
        env = RaceEnv(track_seed="oval")
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.array([0.0, 1.0, 0.0]))
        for _ in range(4):
            _, _, _, _, info = env.step(np.array([steer, 0.5, 0.0]))
        # angle > 0 points left of the track axis; track_pos > 0 is left of the centre line
        assert np.sign(info["angle"]) == sign and np.sign(info["track_pos"]) == sign


def test_a_rolling_start_sets_the_speed_at_reset():
    env = RaceEnv(track_seed="oval", start_speed=12.0)
    _, info = env.reset(seed=0)
    assert info["speed"] == 12.0
    _, _, _, _, info = env.step(np.zeros(3))
    assert 10.0 < info["speed"] < 12.0  # coasting from 12 m/s
    with pytest.raises(ValueError, match="start_speed"):
        RaceEnv(start_speed=-1.0)


def test_a_grid_share_starts_that_share_of_random_resets_on_the_line_from_rest():
    def starts(share: float) -> list[tuple[float, float]]:
        env = RaceEnv(track_seed=3, start="random", start_speed=5.0, grid_share=share)
        out = []
        for i in range(40):
            env.reset(seed=i)
            out.append((env.sim.start_s, env.sim.car.speed))
        return out

    on_grid = [s for s in starts(0.25) if s == (0.0, 0.0)]
    assert 4 <= len(on_grid) <= 18  # 10 expected of 40
    assert all(s == (0.0, 0.0) for s in starts(1.0))
    assert not any(s[0] == 0.0 or s[1] == 0.0 for s in starts(0.0))
    # no share: no extra draw, so each reset's start is the first position the reset seed's
    # stream gives after the track pick, as it was before the option existed
    env = RaceEnv(track_seed=3)
    env.reset(seed=0)
    length = env.sim.track.length
    for i, (start_s, _) in enumerate(starts(0.0)):
        rng, _ = seeding.np_random(i)
        rng.integers(1)  # the track pick
        assert start_s == pytest.approx(rng.uniform(0, length), abs=0.5)
    with pytest.raises(ValueError, match="grid_share"):
        RaceEnv(start="random", grid_share=1.5)
