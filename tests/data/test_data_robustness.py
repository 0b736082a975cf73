import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
from datahelpers import make_sim, record_sim

from pixeldrive.data import CorruptEpisodeError, Dataset, DatasetWriter, record, writer_for_env

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_an_exception_in_the_controller_keeps_every_finished_episode(tmp_path, error):
    env = make_sim(20)
    calls = {"n": 0}

    def controller(obs):
        calls["n"] += 1
        if calls["n"] == 2 * 20 + 7:  # the middle of the third episode
            raise error("controller failed")
        return np.array([0.0, 1.0, 0.0], np.float32)

    with writer_for_env(tmp_path / "d", env, source="sim") as w, \
            pytest.raises(error, match="controller failed"):
        record(env, controller, 5, w, seed=0)
    ds = Dataset(tmp_path / "d")
    assert len(ds) == 2 and [e.steps for e in ds] == [20, 20]
    report = ds.verify()
    assert report.ok and not report.warnings  # the dropped episode left nothing behind
    assert not list((tmp_path / "d" / "episodes").glob(".*partial"))


KILLED_RECORDER = textwrap.dedent("""
    import sys, time
    import numpy as np
    import gymnasium as gym
    import pixeldrive
    from pixeldrive.data import record, writer_for_env

    env = gym.make("pixeldrive/Race-v0", track_seed="oval", max_steps=25)
    calls = [0]
    def controller(obs):
        calls[0] += 1
        if calls[0] == 2 * 25 + 10:
            print("MID", flush=True)
            time.sleep(60)
        return np.array([0.0, 1.0, 0.0], np.float32)
    with writer_for_env(sys.argv[1], env, source="sim") as w:
        record(env, controller, 4, w, seed=0)
""")


def test_a_recorder_killed_mid_episode_leaves_finished_episodes_readable(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", KILLED_RECORDER, str(out)],
                            stdout=subprocess.PIPE, text=True, cwd=ROOT,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert proc.stdout.readline().strip() == "MID"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    ds = Dataset(out)
    assert len(ds) == 2 and ds.total_steps == 50
    report = ds.verify()
    assert report.ok
    assert len(report.warnings) == 1 and "interrupted recording" in report.warnings[0]
    # the next recording clears the leftover and goes on numbering after the finished ones
    record_sim(out, episodes=1, max_steps=25, controller="zero")
    ds = Dataset(out)
    assert ds.indices == [0, 1, 2] and not ds.verify().warnings


def test_append_adds_episodes_and_replacing_needs_force(tmp_path):
    path = tmp_path / "a"
    record_sim(path, episodes=2, max_steps=10)
    record_sim(path, episodes=1, max_steps=10)
    assert Dataset(path).indices == [0, 1, 2]
    with pytest.raises(ValueError, match="cannot append.*force"):
        DatasetWriter(path, source="screen")  # another source is not appended silently
    with pytest.raises(ValueError, match="cannot append.*frame size"):
        DatasetWriter(path, source="sim", frame_shape=(64, 64))
    assert len(Dataset(path)) == 3
    record_sim(path, episodes=1, max_steps=10, force=True)
    assert Dataset(path).indices == [0]


def test_a_folder_that_is_not_a_dataset_is_never_written_into(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    for force in (False, True):
        with pytest.raises(ValueError, match="not a pixeldrive dataset"):
            DatasetWriter(tmp_path / "mine", source="sim", force=force)
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    with pytest.raises(FileNotFoundError, match="no manifest.json"):
        Dataset(tmp_path / "mine")


def test_two_writers_cannot_write_one_dataset(tmp_path):
    with DatasetWriter(tmp_path / "l", source="sim"), \
            pytest.raises(RuntimeError, match="another process"):
        DatasetWriter(tmp_path / "l", source="sim")
    DatasetWriter(tmp_path / "l", source="sim").close()  # free again once the first is closed


def _corrupt_chunk(path: Path) -> None:
    with h5py.File(path, "r") as f:
        info = f["observations"].id.get_chunk_info(0)
    with open(path, "r+b") as f:
        f.seek(info.byte_offset + info.size // 2)
        f.write(bytes(64))


@pytest.mark.parametrize("damage", ["truncate", "flip"])
def test_damaged_file_is_named_and_earlier_episodes_stay_readable(sim_dataset, damage):
    path, captured = sim_dataset
    ds = Dataset(path)
    bad = ds.paths[1]
    if damage == "truncate":
        os.truncate(bad, bad.stat().st_size // 2)
    else:
        _corrupt_chunk(bad)
    np.testing.assert_array_equal(ds.episode(0).frames[-1], captured[0]["obs"][-1][-1])
    with pytest.raises(CorruptEpisodeError) as exc:
        ds.episode(1)
    assert "episode 1" in str(exc.value) and str(bad) in str(exc.value)
    assert exc.value.index == 1 and exc.value.path == bad
    seen = []
    with pytest.raises(CorruptEpisodeError, match="episode 1"):
        for ep in ds:
            seen.append(ep.index)
    assert seen == [0]
    report = ds.verify()
    assert not report.ok and report.episodes == 2
    assert len(report.problems) == 1 and str(bad) in report.problems[0]
    assert Dataset(path).episode(2).steps == len(captured[2]["actions"])


def test_verify_catches_an_episode_that_does_not_end_at_its_last_step(sim_dataset):
    path, _ = sim_dataset
    p = Dataset(path).paths[0]
    with h5py.File(p, "r+") as f:
        f["terminations"][0] = True
    report = Dataset(path).verify()
    assert not report.ok and "only end, at its last step" in report.problems[0]


def test_an_unreadable_manifest_is_an_error_naming_it(tmp_path):
    record_sim(tmp_path / "m", episodes=1, max_steps=5)
    (tmp_path / "m" / "manifest.json").write_text("{not json")
    with pytest.raises(RuntimeError, match="manifest.json: unreadable manifest"):
        Dataset(tmp_path / "m")


def test_verify_reads_the_colour_frames_too(tmp_path):
    record_sim(tmp_path / "raw", episodes=1, max_steps=4, raw=True)
    path = Dataset(tmp_path / "raw").paths[0]
    with h5py.File(path, "r") as f:
        info = f["raw"].id.get_chunk_info(2)
    with open(path, "r+b") as f:
        f.seek(info.byte_offset + info.size // 2)
        f.write(bytes(64))
    ds = Dataset(tmp_path / "raw")
    assert ds.episode(0).steps == 4  # the gray frames are intact
    report = ds.verify()
    assert not report.ok and "episode 0" in report.problems[0] and "checksum" in report.problems[0]


def test_ctrl_c_during_cli_recording_keeps_finished_episodes(tmp_path):
    out = tmp_path / "ctrlc"
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from pixeldrive.cli import main; sys.exit(main())",
         "record", "--out", str(out), "--episodes", "1000", "--max-steps", "40",
         "--track-seed", "oval"],
        stderr=subprocess.PIPE, text=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        for line in proc.stderr:
            if line.startswith("episode 1:"):
                break
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err[-2000:]
    kept = int(err.split("stopped: ")[1].split()[0])
    ds = Dataset(out)
    assert len(ds) == kept >= 2 and ds.verify().ok
    assert not list((out / "episodes").glob(".*partial"))
