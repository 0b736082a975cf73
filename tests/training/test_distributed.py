"""Training with env actors on Ray: segments rebuild the env's transitions exactly, a two-actor
run leaves a run folder that `--resume` continues, and a killed actor is replaced while the
run goes on."""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from training_testlib import ENV_ID, make_config

from pixeldrive.agents.replay import ReplayMemory
from pixeldrive.distributed.segments import SegmentRecorder

# the actors import the test env's module themselves: gym:MODULE:ID
SOURCE = f"gym:training_testlib:{ENV_ID}"


def _stacks(rng: np.random.Generator, steps: int, stack: int = 3):
    """Observations of a frame-stacked env: the first frame repeated, then one new a step."""
    frames = [rng.integers(0, 255, (8, 8), dtype=np.uint8) for _ in range(steps + 1)]
    window = [frames[0]] * stack
    out = [np.stack(window)]
    for f in frames[1:]:
        window = window[1:] + [f]
        out.append(np.stack(window))
    return out


def test_a_segment_sends_each_frame_once_and_rebuilds_every_transition() -> None:
    rng = np.random.default_rng(3)
    obs = _stacks(rng, 10)
    rec = SegmentRecorder(images=True)
    rec.start(obs[0])
    for t in range(10):
        rec.add(t % 3, float(t), obs[t + 1])
    seg = rec.take(0, 0, 0, 0, terminated=True, truncated=False, episode_end=None,
                   action_dtype=np.int64)
    assert seg.observations.shape == (3 + 10, 8, 8)  # the first stack, then a frame a step
    rows = list(seg.transitions())
    assert len(rows) == 10
    for t, (o, a, r, n, term, trunc) in enumerate(rows):
        assert np.array_equal(o, obs[t]) and np.array_equal(n, obs[t + 1])
        assert (a, r, term, trunc) == (t % 3, float(t), t == 9, False)


def test_segments_of_two_actors_interleaved_sample_as_their_own_stacks() -> None:
    """Two actors' halves of episodes arrive in turns; each continuation after the other
    actor's piece starts a new stretch of frames, so no stack splices the two."""
    rng = np.random.default_rng(4)
    a, b = _stacks(rng, 8), _stacks(rng, 8)
    memory = ReplayMemory(100, (3, 8, 8), seed=0)
    expected = {}
    for lo, hi in ((0, 4), (4, 8)):
        for obs in (a, b):
            rec = SegmentRecorder(images=True)
            rec.start(obs[lo])
            for t in range(lo, hi):
                rec.add(len(expected), 0.0, obs[t + 1])
                expected[len(expected)] = (obs[t], obs[t + 1])
            memory.end_episode()
            for row in rec.take(0, 0, 0, lo, False, False, None, np.int64).transitions():
                memory.add(*row)
    batch = memory.sample(64)
    for action, o, n in zip(batch.actions, batch.obs, batch.next_obs, strict=True):
        assert np.array_equal(o, expected[int(action)][0])
        assert np.array_equal(n, expected[int(action)][1])


def test_a_stack_that_does_not_slide_is_refused() -> None:
    rng = np.random.default_rng(5)
    obs = _stacks(rng, 2)
    rec = SegmentRecorder(images=True)
    rec.start(obs[0])
    with pytest.raises(ValueError, match="do not slide by one frame"):
        rec.add(0, 0.0, obs[0][::-1].copy() + 1)


@pytest.fixture(scope="module")
def local_ray() -> Iterator[None]:
    """One local Ray for the module's runs (it takes seconds to start); its workers find the
    test env's module on PYTHONPATH."""
    ray = pytest.importorskip("ray", reason="the distributed extra is not installed")
    here = str(Path(__file__).resolve().parent)
    before = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (here, before) if p)
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING",
             object_store_memory=128 * 2**20)
    yield
    ray.shutdown()
    if before is None:
        os.environ.pop("PYTHONPATH", None)
    else:
        os.environ["PYTHONPATH"] = before


def _config(steps: int, **overrides):
    return make_config("dqn", **{"env.source": SOURCE, "total_steps": steps,
                                 "distributed.workers": 2, "distributed.segment_steps": 10,
                                 "distributed.publish_interval": 20, **overrides})


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.mark.timeout(600)  # four actor processes start: minutes on a loaded 2-core machine
def test_a_two_actor_run_outlives_a_killed_actor_and_resume_continues_it(
        local_ray: None, run_dir: Path) -> None:
    from pixeldrive.distributed.learner import DistributedTrainer
    from pixeldrive.train import load_run_config

    killed: list[int] = []
    trainer: DistributedTrainer | None = None

    def progress(row: dict) -> None:  # one actor crashes once the run is under way
        if row["kind"] == "episode" and row["steps"] >= 60 and not killed:
            trainer.pool.kill(0)
            killed.append(row["steps"])

    trainer = DistributedTrainer(_config(200), run_dir, progress=progress)
    result = trainer.train()
    assert killed and result["stop_reason"] == "total_steps" and result["steps"] == 200
    wire = trainer.throughput()
    assert wire["actor_restarts"] == 1 and trainer.pool.generation == [1, 0]
    # an update a transition from start_training_at (100) on: the one-process ratio
    assert result["updates"] == 101
    episodes = _rows(run_dir / "episodes.jsonl")
    # 20-step episodes: at most 10 in 200 steps, less those still under way at the end; the
    # killed actor's unfinished episode is dropped whole (where the kill lands between its
    # episodes, nothing of it was counted and all 10 can finish)
    assert len(episodes) == result["episodes"] and 6 <= len(episodes) <= 10
    assert all(e["episode_steps"] == 20 for e in episodes)
    assert wire["publishes"] >= 2
    # segments of 10 steps of a 20-step episode carry 2 + 10 frames of 56² bytes, then an
    # int64 action and a float32 reward a transition: 1.2 frames and 12 bytes
    assert wire["bytes_per_transition"] == pytest.approx(56 * 56 * 1.2 + 12)
    assert (run_dir / "checkpoints" / "latest").is_file() and (run_dir / "report.json").is_file()

    # resumed with one actor (--workers may change) for up to 200 steps more, stopped by a
    # Ctrl-C after its first episode: it finishes the step, saves and writes the report
    cfg = load_run_config(run_dir)
    cfg = cfg.model_copy(update={"total_steps": 400, "distributed": cfg.distributed.model_copy(
        update={"workers": 1})})

    def interrupt(row: dict) -> None:
        if row["kind"] == "episode":
            os.kill(os.getpid(), signal.SIGINT)

    resumed = DistributedTrainer(cfg, run_dir, resume=True, progress=interrupt)
    assert resumed.counters.steps == 200
    again = resumed.train()
    # the one actor's first episode, 20 steps from a fresh reset, ends at step 220
    assert again["stop_reason"] == "SIGINT" and again["steps"] == 220
    assert again["episodes"] == result["episodes"] + 1
    # a resumed run refills its replay for start_training_at (100) steps before updating
    assert again["updates"] == result["updates"]
    latest = (run_dir / "checkpoints" / "latest").read_text().strip()
    assert latest == f"step-{again['steps']:09d}"
    later = _rows(run_dir / "episodes.jsonl")
    assert [e["episode"] for e in later] == list(range(len(later)))
    assert load_run_config(run_dir).distributed.workers == 1
    assert json.loads((run_dir / "report.json").read_text())["steps"] == again["steps"]

def test_workers_without_ray_installed_is_one_line_naming_the_extra(
        monkeypatch: pytest.MonkeyPatch, run_dir: Path, capsys: pytest.CaptureFixture) -> None:
    import sys

    from pixeldrive.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # what `import ray` meets where it is absent
    code = main(["train", "--config", "dqn", "--workers", "2", "--steps", "10",
                 "--run-dir", str(run_dir)])
    err = capsys.readouterr().err
    assert code == 2 and "pip install 'pixeldrive[distributed]'" in err
    assert "Traceback" not in err and not run_dir.exists()
