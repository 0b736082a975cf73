"""`record --source screen` on synthetic road pictures (ScreenEnv's `source=`, the null
actuator): no display, no game. The road follower teaches, an agent cloned from it drives
with the follower's answers stored (DAgger), and `train --config torcs-imitation` clones."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from pixeldrive.capture import Frame, Region
from road_frames import perspective, synthetic

from pixeldrive.cli import main
from pixeldrive.data import Dataset
from pixeldrive.envs.preprocess import preprocess_frame
from pixeldrive.games import ResetConfig, load_profile
from pixeldrive.play_screen import ScreenPlayOptions
from pixeldrive.record_screen import ScreenRecordOptions, screen_recording
from pixeldrive.road_follower import RoadFollower

STEPS = 6  # per episode


class RoadVideo:
    """Frame k shows a straight road whose centre swings with k, so the follower's steer
    changes from frame to frame; the same k always gives the same picture."""

    def __init__(self) -> None:
        self.k = 0

    @staticmethod
    def picture(k: int) -> np.ndarray:
        centre = 320 + 120 * np.sin(k / 3)
        return synthetic(lambda y: centre, perspective)

    def grab(self) -> Frame:
        image = self.picture(self.k)
        frame = Frame(image, time.monotonic(), self.k, False, Region(0, 0, 640, 480))
        self.k += 1
        return frame

    def close(self) -> None:
        pass


@pytest.fixture(scope="module")
def torcs():
    # no reset keys (no keyboard here) and no HUD (the pictures have none: speed unknown)
    return load_profile("torcs").model_copy(update={"reset": ResetConfig(), "hud": None})


def recording(torcs, out: Path, **fields) -> ScreenRecordOptions:
    checkpoint = fields.pop("checkpoint", None)
    session = ScreenPlayOptions(torcs, actuator="null", control_hz=100, max_steps=STEPS,
                                checkpoint=checkpoint)
    return ScreenRecordOptions(str(out), session, **fields)


def follower_on(torcs, frames: list[np.ndarray]) -> np.ndarray:
    """What a fresh road follower answers on `frames` in turn (speed unread)."""
    driver = RoadFollower(torcs.road_follower)
    return np.array([driver.act(f, None)[0] for f in frames], np.float32)


def run(options: ScreenRecordOptions) -> tuple[list, list[list[int]]]:
    """Records `options`; the summaries and each episode's source frame numbers."""
    video = RoadVideo()
    starts = []
    with screen_recording(options, source=video, log=lambda line: None) as rec:
        summaries = rec.run(on_episode=lambda s: starts.append(video.k))
    firsts = [0, *starts[:-1]]
    return summaries, [list(range(a, b)) for a, b in zip(firsts, starts, strict=True)]


@pytest.fixture(scope="module")
def teacher(torcs, tmp_path_factory):
    """Two episodes of the road follower, disturbed, with the captured pictures (--raw), and
    the source frames of each."""
    out = tmp_path_factory.mktemp("rec") / "torcs-teacher"
    summaries, frames = run(recording(torcs, out, episodes=2, disturb=(0.5, 0.0, 0.0), raw=True))
    return out, summaries, frames


def test_the_teacher_dataset_stores_the_followers_commands_on_its_frames(torcs, teacher):
    out, summaries, frames = teacher
    assert [s.steps for s in summaries] == [STEPS, STEPS]
    ds = Dataset(out)
    assert ds.manifest["source"] == "screen" and ds.manifest["game_profile"] == "torcs"
    assert ds.frame_shape == (128, 128) and ds.stack == 4 and ds.verify().ok
    for i, numbers in enumerate(frames):
        ep = ds.episode(i, raw=True)
        pictures = [RoadVideo.picture(k) for k in numbers]
        assert len(pictures) == STEPS + 1  # the reset's frame and one per step
        # the observations have the profile's mask (the G graph, x 468-639, y 340-451) black
        blanked = [p.copy() for p in pictures]
        for b in blanked:
            b[340:452, 468:640] = 0
        np.testing.assert_array_equal(ep.frames, [preprocess_frame(b, 128) for b in blanked])
        np.testing.assert_array_equal(ep.raw, pictures)  # --raw: the captured pictures
        # the follower acts on the picture before each step; the last picture has no step
        np.testing.assert_allclose(ep.actions, follower_on(torcs, pictures[:-1]), atol=1e-6)
        assert np.ptp(ep.actions[:, 0]) > 0.2, "the road swings: so does the steer"
        assert "speed" not in ep.info_columns  # the sim's ground truth exists only there
        assert ep.meta["controller"] == "road-follower" and ep.meta["game"] == "torcs"


def test_disturb_changes_the_executed_steer_but_not_the_stored_one(teacher):
    out, _, _ = teacher
    ep = Dataset(out).episode(0)
    executed = np.array([ep.info(t + 1)["executed_steer"] for t in range(STEPS)])
    stored = ep.actions[:, 0]
    assert np.abs(executed - stored).max() > 0.05
    assert ep.meta["disturbance"] == [0.5, 0.0, 0.0]


def test_a_cloned_agent_drives_while_the_follower_labels(torcs, teacher, tmp_path):
    out, _, _ = teacher
    run_dir = tmp_path / "torcs-bc"
    small = ["network.width=0.25", "network.features=32", "network.hidden=32",
             "critic.hidden=32", "demonstrations.pretrain_updates=3",
             "demonstrations.batch_size=4", "num_threads=1", "tensorboard=false"]
    assert main(["train", "--config", "torcs-imitation", "--run-dir", str(run_dir),
                 "--set", f"demonstrations.dataset={out}",
                 *[a for s in small for a in ("--set", s)]]) == 0
    assert (run_dir / "checkpoints" / "latest").exists()
    assert not (run_dir / "evals.jsonl").exists(), "cloning only: nothing evaluated in the sim"

    # DAgger: the agent drives, the dataset stores the follower's answer on the same frames
    dagger = tmp_path / "dagger"
    summaries, frames = run(recording(torcs, dagger, episodes=1, steps=4,
                                      controller="agent", checkpoint=str(run_dir),
                                      label="road-follower"))
    ep = Dataset(dagger).episode(0)
    assert summaries[0].steps == 4 and ep.truncations[-1], "the budget cut the episode"
    pictures = [RoadVideo.picture(k) for k in frames[0]]
    np.testing.assert_allclose(ep.actions, follower_on(torcs, pictures[:-1]), atol=1e-6)
    from pixeldrive.saved import load_agent

    _, agent, _ = load_agent(str(run_dir))
    act = agent.greedy()
    driven = np.array([act(ep.observation(t)) for t in range(4)])
    # what the actuator got: the agent's pedals (its steer is rate-limited on the way)
    applied = np.array([ep.info(t + 1)["action_in_flight"] for t in range(4)])
    np.testing.assert_allclose(applied[:, 1:], driven[:, 1:], atol=1e-5)
    assert not np.allclose(driven, ep.actions, atol=0.05), "the agent drove, not the follower"
    assert ep.meta["label"] == "road-follower" and ep.meta["controller"] == "agent"


def test_a_budget_in_seconds_ends_the_recording_with_the_episode_kept(torcs, tmp_path):
    summaries, _ = run(recording(torcs, tmp_path / "ds", seconds=0.02))
    ds = Dataset(tmp_path / "ds")
    assert len(summaries) == len(ds) == 1 and 1 <= summaries[0].steps < STEPS
    assert ds.episode(0).info_changes["termination"][-1][1] == "budget"


@pytest.mark.parametrize("argv, message", [
    (["--source", "screen", "--seconds", "0"], "--seconds must be positive"),
    (["--source", "screen", "--camera", "driver", "--seconds", "5"], "--camera: only for --source sim"),
    (["--headless", "--episodes", "1"], "--headless: only for --source screen"),
    (["--source", "screen", "--controller", "expert", "--steps", "5"], "drives only the sim"),
    (["--source", "screen", "--label", "expert", "--steps", "5"], "--label road-follower"),
    (["--controller", "road-follower"], "drives only the screen"),
    (["--source", "screen", "--controller", "agent", "--steps", "5"], "needs --checkpoint"),
])
def test_bad_screen_record_arguments_are_one_line_errors(argv, message, tmp_path, capsys):
    assert main(["record", "--out", str(tmp_path / "x"), *argv]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


class GaugeVideo(RoadVideo):
    """RoadVideo with TORCS's G graph drawn from the corner (560, 400): frame k steers
    (k % 5 - 2) * 10 px to the right (1/8 of lock each), and throttles k * 4 px up."""

    @staticmethod
    def picture(k: int) -> np.ndarray:
        image = RoadVideo.picture(k)
        image[398:402, 558:562] = (0, 0, 255)
        right = (k % 5 - 2) * 10
        image[398:402, min(560, 560 + right):max(560, 560 + right)] = (0, 0, 255)
        image[400 - 4 * k:400, 558:562] = (0, 0, 255)
        return image


def test_the_games_own_driver_is_stored_as_its_gauge_reads(torcs, tmp_path: Path) -> None:
    out = tmp_path / "robot"
    video = GaugeVideo()
    options = recording(torcs, out, controller="game", episodes=1)
    with screen_recording(options, source=video, log=lambda line: None) as rec:
        assert rec.screen.actuator.__class__.__name__ == "NullActuator", "nothing is sent"
        rec.run()
    ep = Dataset(out).episode(0)
    # the reset's picture is frame 0, step k acts on picture k
    steer = [(k % 5 - 2) * 10 / 80 for k in range(STEPS)]
    accel = [min(1.0, 4 * k / 40) if 4 * k > 2 else 0.0 for k in range(STEPS)]
    np.testing.assert_allclose(ep.actions[:, 0], steer, atol=1e-6)
    np.testing.assert_allclose(ep.actions[:, 1], accel, atol=1e-6)
    np.testing.assert_allclose(ep.actions[:, 2], 0.0)


def test_the_games_own_driver_needs_a_gauge_and_takes_no_label(torcs, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="--label and --disturb do not apply"):
        recording(torcs, tmp_path / "x", controller="game", label="road-follower", episodes=1)
    bare = torcs.model_copy(update={"control_gauge": None})
    with pytest.raises(ValueError, match="no `control_gauge` section"):
        with screen_recording(recording(bare, tmp_path / "y", controller="game", episodes=1),
                              source=GaugeVideo(), log=lambda line: None):
            pass
