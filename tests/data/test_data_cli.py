import json

import cv2
import numpy as np
import pytest

from pixeldrive.cli import main
from pixeldrive.data import Dataset


def _json_lines(out: str) -> list[dict]:
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def test_record_append_replay_info_verify(tmp_path, capsys):
    out = str(tmp_path / "ds")
    base = ["record", "--out", out, "--max-steps", "25", "--track-seed", "oval"]
    assert main(base + ["--episodes", "2", "--controller", "random"]) == 0
    assert main(base + ["--episodes", "1", "--controller", "expert", "--seed", "4"]) == 0
    ds = Dataset(out)
    assert len(ds) == 3 and ds.manifest["env_spec"]["id"] == "pixeldrive/Race-v0"
    meta = ds.episode(2).meta
    assert meta["controller"] == "expert" and ds.episode(2).seed == 4
    assert meta["env_spec"]["kwargs"]["track_seed"] == "oval"
    capsys.readouterr()

    video = tmp_path / "replay.mp4"
    assert main(["replay", out, "--json", "--video", str(video)]) == 0
    rows = _json_lines(capsys.readouterr().out)
    assert [r["episode"] for r in rows] == [0, 1, 2]
    for r, i in zip(rows, range(3), strict=True):
        assert r["steps"] == ds.episode_info(i).steps
        assert r["return"] == pytest.approx(ds.episode_info(i).total_reward)
    assert rows[2]["mean_speed"] > 5 and rows[2]["laps"] > 0  # the expert drives off the grid
    cap = cv2.VideoCapture(str(video))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == sum(r["steps"] for r in rows)
    cap.release()

    assert main(["dataset", "info", out, "--json"]) == 0
    info = _json_lines(capsys.readouterr().out)[0]
    assert info["episodes"] == 3 and info["frames"] == info["steps"] + 3
    assert 0 < info["bytes_per_frame"] < 16384 and info["read_frames_per_s"] > 0
    assert main(["dataset", "verify", out]) == 0
    assert "OK: 3 episodes" in capsys.readouterr().err


def test_verify_off_a_terminal_prints_a_progress_line_every_interval(tmp_path, capsys,
                                                                     monkeypatch):
    import pixeldrive.cli.data as data_cli
    from pixeldrive.cli.common import LogProgress, progress_bar

    out = str(tmp_path / "ds")
    assert main(["record", "--out", out, "--max-steps", "10", "--episodes", "3"]) == 0
    assert isinstance(progress_bar("verify", live=False), LogProgress)
    assert not isinstance(progress_bar("verify", live=True), LogProgress)
    now = [0.0]

    def clock() -> float:  # 20 s pass at each look: 40 s by the second episode, 20 more by the third
        now[0] += 20.0
        return now[0]

    monkeypatch.setattr(data_cli, "progress_bar",
                        lambda what: LogProgress(what, every_s=30.0, clock=clock))
    capsys.readouterr()
    assert main(["dataset", "verify", out]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("verify")]
    assert lines == ["verify 2 / 3"], lines


def test_log_progress_waits_an_interval_and_shows_status_and_unknown_totals(capsys) -> None:
    from pixeldrive.cli.common import LogProgress

    now = [0.0]
    bar = LogProgress("import", every_s=30.0, clock=lambda: now[0])
    with bar:
        task = bar.add_task("import", total=None, status="")
        bar.update(task, completed=5)  # work that ends within the interval prints nothing
        now[0] = 31.0
        bar.update(task, completed=40, status="row 40")
        now[0] = 45.0
        bar.advance(task)
        now[0] = 62.0
        bar.update(task, total=100, advance=9)
    assert capsys.readouterr().err.splitlines() == ["import 40 | row 40", "import 50 / 100 | row 40"]


def test_record_needs_force_to_replace_and_verify_fails_on_damage(tmp_path, capsys):
    out = str(tmp_path / "ds")
    assert main(["record", "--out", out, "--max-steps", "10", "--episodes", "2"]) == 0
    assert main(["record", "--out", out, "--max-steps", "10", "--force"]) == 0
    assert len(Dataset(out)) == 1
    path = Dataset(out).paths[0]
    path.write_bytes(path.read_bytes()[:2000])
    capsys.readouterr()
    assert main(["dataset", "verify", out]) == 1
    err = capsys.readouterr().err.replace("\n", "")
    assert "episode 0" in err and "episode_000000.h5" in err and "truncated" in err


def test_import_through_the_cli(tmp_path, capsys):
    (tmp_path / "img").mkdir()
    lines = ["frame,t,wheel,pedal"]
    for i in range(5):
        cv2.imwrite(str(tmp_path / "img" / f"{i}.png"), np.full((30, 40, 3), 40 * i, np.uint8))
        lines.append(f"{i}.png,{i / 10},{200 * i},{i}")
    (tmp_path / "log.csv").write_text("\n".join(lines) + "\n")
    out = str(tmp_path / "ds")
    args = ["dataset", "import", str(tmp_path / "img"), str(tmp_path / "log.csv"), "--out", out,
            "--map", "image=frame,timestamp=t,steer=wheel:-1000:1000,accel=pedal:0:4"]
    assert main(args) == 0
    ep = Dataset(out).episode(0)
    np.testing.assert_allclose(ep.actions[:, 0], [0, 0.2, 0.4, 0.6], atol=1e-6)
    np.testing.assert_allclose(ep.actions[:, 1], [0, 0.25, 0.5, 0.75], atol=1e-6)
    assert ep.frames[3].mean() == 120
    capsys.readouterr()
    assert main(["replay", out]) == 0
    assert "4 steps  return —" in capsys.readouterr().err


def test_errors_are_one_line_and_exit_2(tmp_path, capsys):
    assert main(["replay", str(tmp_path / "nothing")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["dataset", "info", str(tmp_path)]) == 2
    assert "not a pixeldrive dataset" in capsys.readouterr().err
    assert main(["record", "--out", str(tmp_path / "x"), "--episodes", "0"]) == 2
    assert main(["dataset"]) == 2
    with pytest.raises(SystemExit):
        main(["record", "--out", str(tmp_path / "y"), "--source", "video"])


def test_a_steps_budget_records_until_spent_and_keeps_the_episode_it_cuts(tmp_path):
    out = str(tmp_path / "ds")
    assert main(["record", "--out", out, "--max-steps", "20", "--track-seed", "oval",
                 "--controller", "random", "--steps", "30"]) == 0
    ds = Dataset(out)
    # 20 steps (the time limit), then 10 of the next episode, which the budget ends
    assert [ds.episode_info(i).steps for i in range(len(ds))] == [20, 10]
    assert ds.episode(1).truncations[-1] and ds.episode(1).info(10)["termination"] == "budget"
