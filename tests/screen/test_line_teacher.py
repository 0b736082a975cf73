"""The line teacher: registration against a reference drive, its labels, `dataset relabel`."""

from __future__ import annotations

import numpy as np
import pytest

from pixeldrive.data import Dataset, DatasetWriter
from pixeldrive.line_teacher import (
    LineTeacher,
    LineTeacherConfig,
    Match,
    ReferenceDrive,
    matched_steps,
)
from pixeldrive.relabel import RelabelError, relabel_dataset

H = W = 128


def _scenes(n: int, seed: int = 0) -> np.ndarray:
    """n smooth random textures, different enough from each other to tell apart."""
    import cv2

    rng = np.random.default_rng(seed)
    coarse = rng.random((n, 24, 24)).astype(np.float32)
    return np.stack([np.clip(cv2.resize(c, (W, H), interpolation=cv2.INTER_CUBIC) * 255, 0,
                             255).astype(np.uint8) for c in coarse])


def _moved(frame: np.ndarray, offset: float, yaw: float, horizon: float = 0.5) -> np.ndarray:
    """The frame as seen from a car `offset` (bottom row) and `yaw` (every row) to the side,
    fractions of the width, written out row by row from the flat-road rule: row r moves right
    by yaw*W + offset*W*(r - horizon*H)/(H - horizon*H) below the horizon, yaw*W above."""
    out = np.empty(frame.shape, np.float64)
    cols = np.arange(W, dtype=np.float64)
    for r in range(H):
        below = max(0.0, r - horizon * H) / (H - horizon * H)
        shift = yaw * W + offset * W * below
        out[r] = np.interp(cols - shift, cols, frame[r].astype(np.float64))
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def _reference(n: int = 40, steer: float = 0.1, speed: float = 100.0) -> ReferenceDrive:
    actions = np.tile(np.array([steer, 0.8, 0.0], np.float32), (n, 1))
    actions[:, 0] += np.linspace(0, 0.2, n, dtype=np.float32)  # each place its own steer
    return ReferenceDrive(_scenes(n), actions, np.full(n, speed))


def test_a_moved_view_is_found_with_its_place_offset_and_yaw() -> None:
    ref = _reference()
    teacher = LineTeacher(ref, static=np.zeros((H, W), bool))
    for k, offset, yaw in [(7, 0.1, 0.03), (21, -0.2, -0.06), (33, 0.0, 0.0)]:
        m = teacher.match(_moved(ref.frames[k], offset, yaw))
        assert m.index == k
        assert m.offset == pytest.approx(offset, abs=0.02)
        assert m.yaw == pytest.approx(yaw, abs=0.008)


def test_still_overlay_pixels_do_not_pull_the_match() -> None:
    """A HUD box, the same in every frame, would match best unmoved; it is left out."""
    ref = _reference()
    frames = ref.frames.copy()
    hud = _scenes(1, seed=7)[0][64:128, 0:80]  # a big textured still overlay, lower left
    frames[:, 64:128, 0:80] = hud
    ref = ReferenceDrive(frames, ref.actions, ref.speeds)
    teacher = LineTeacher(ref)  # the still pixels found on the reference itself
    query = _moved(_scenes(40)[12], 0.15, 0.05)
    query[64:128, 0:80] = hud  # the overlay stays where the screen draws it
    m = teacher.match(query)
    assert m.index == 12
    assert m.offset == pytest.approx(0.15, abs=0.02)
    assert m.yaw == pytest.approx(0.05, abs=0.008)


def test_tracking_follows_the_drive_and_relocates_after_a_jump() -> None:
    ref = _reference(40)
    cfg = LineTeacherConfig(relocate_every=5)
    teacher = LineTeacher(ref, cfg, static=np.zeros((H, W), bool))
    # the car passes places 3..12 at one a step, then is seen at 30..34 (a cut the window
    # ahead, 8 frames, cannot reach: found at the next relocation)
    order = list(range(3, 13)) + list(range(30, 35))
    matches = teacher.track([_moved(ref.frames[k], 0.05, -0.02) for k in order])
    got = [m.index for m in matches]
    assert got[:10] == order[:10]
    assert got[10] == 30  # step 10 is a relocation step (10 % 5 == 0)
    assert got[11:] == order[11:]


def test_window_stays_inside_one_recorded_episode() -> None:
    frames = _scenes(20)
    frames[10:] = frames[:10]  # the second episode shows the same places again
    actions = np.zeros((20, 3), np.float32)
    actions[10:, 0] = 0.5
    ref = ReferenceDrive(frames, actions, np.full(20, 80.0), starts=(0, 10))
    teacher = LineTeacher(ref, static=np.zeros((H, W), bool))
    m = teacher.match(frames[4], near=2)
    assert m.index == 4  # the window of episode 0, not its twin at 14
    m = teacher.match(frames[4], near=12)
    assert m.index == 14


def test_label_is_the_reference_steer_plus_the_corrections_and_speed_pedals() -> None:
    ref = ReferenceDrive(_scenes(3), np.array([[0.1, 1, 0]] * 3, np.float32),
                         np.array([100.0, 100.0, np.nan]))
    t = LineTeacher(ref, static=np.zeros((H, W), bool))
    # steer 0.1 + 3.8 * 0.05 + 0.6 * (72 / 36) * 0.1 = 0.1 + 0.19 + 0.12 = 0.41;
    # target 0.6 * 100 = 60 km/h: at 60 the pedals cruise (throttle 0.5), at 50 (10 below)
    # full throttle 0.5 + 10 / 20, no brake
    a = t.label(Match(0, 0.1, 0.05, 0.0), 36.0)
    assert a[0] == pytest.approx(0.41, abs=1e-5)
    assert t.label(Match(0, 0.0, 0.0, 0.0), 60.0).tolist() == pytest.approx([0.1, 0.5, 0.0])
    assert t.label(Match(0, 0.0, 0.0, 0.0), 50.0).tolist() == pytest.approx([0.1, 1.0, 0.0])
    # at 90 km/h: 30 above the target, 20 past the dead band: brake 20 / 30, no throttle
    a = t.label(Match(1, 0.0, 0.0, 0.0), 90.0)
    assert a.tolist() == pytest.approx([0.1, 0.0, 2 / 3], abs=1e-6)
    # at 65: above the target but inside the dead band: throttle 0.5 - 5/20, no brake
    a = t.label(Match(1, 0.0, 0.0, 0.0), 65.0)
    assert a.tolist() == pytest.approx([0.1, 0.25, 0.0])
    # at 216 km/h the offset's gain is a third: 0.1 + 0.6 * (72 / 216) * -0.3 = 0.04
    assert t.label(Match(0, -0.3, 0.0, 0.0), 216.0)[0] == pytest.approx(0.04, abs=1e-5)
    # a slow car's offset gain is capped at 3x: 0.1 + 0.6 * 3 * 0.2 = 0.46
    assert t.label(Match(0, 0.2, 0.0, 0.0), 5.0)[0] == pytest.approx(0.46, abs=1e-5)
    # the steer is clipped (0.1 + 0.57 + 0.43 > 1); an unread reference speed targets
    # min_speed_kmh (30): at 30 km/h the pedals cruise
    assert t.label(Match(2, 0.3, 0.15, 0.0), 30.0).tolist() == pytest.approx([1.0, 0.5, 0.0])
    # a moved-right view steers right of the reference (the line lies to the right)
    assert t.label(Match(0, 0.0, 0.02, 0.0), 72.0)[0] > 0.1 > \
        t.label(Match(0, 0.0, -0.02, 0.0), 72.0)[0]


def test_reference_shapes_are_checked() -> None:
    with pytest.raises(ValueError, match="one action"):
        ReferenceDrive(_scenes(3), np.zeros((2, 3), np.float32), np.zeros(3))
    with pytest.raises(ValueError, match="ascend from 0"):
        ReferenceDrive(_scenes(3), np.zeros((3, 3), np.float32), np.zeros(3), starts=(1,))


def _write(root, frames, actions, speeds, track, game="torcs", source="screen") -> None:
    with DatasetWriter(root, source=source, game_profile=game) as w:
        w.begin_episode(frames[0], {"hud": {"speed": speeds[0]}}, meta={"track": track})
        for t in range(len(actions)):
            w.add_step(actions[t], 0.0, False, t == len(actions) - 1, frames[t + 1],
                       {"hud": {"speed": speeds[t + 1]}})
        w.end_episode()


def test_relabel_dataset_writes_the_teachers_labels(tmp_path) -> None:
    scenes = _scenes(30)
    steer = np.linspace(-0.2, 0.2, 30, dtype=np.float32)
    ref_actions = np.stack([steer, np.full(30, 0.9), np.zeros(30)], axis=1).astype(np.float32)
    _write(tmp_path / "ref", scenes, ref_actions[:-1], [120.0] * 30, "g-track-1")
    # the student drove places 5..15 moved 0.1 to the right of the line, at 72 km/h (the
    # target: 0.6 * 120), commanding nothing useful
    student = np.stack([_moved(scenes[k], 0.1, 0.0) for k in range(5, 16)])
    _write(tmp_path / "student", student, np.zeros((10, 3), np.float32), [72.0] * 11,
           "g-track-1")
    s = relabel_dataset(tmp_path / "student", tmp_path / "ref", tmp_path / "out",
                        LineTeacherConfig())
    assert (s.episodes, s.steps, s.tracks) == (1, 10, {"g-track-1": 10})
    ep = Dataset(tmp_path / "out")[0]
    assert np.array_equal(ep.frames, student)
    # step t acts on frame t, the view of place 5 + t: its steer plus 0.6 * (72/72) * 0.1
    expect = steer[5:15] + 0.6 * 0.1
    assert ep.actions[:, 0] == pytest.approx(expect, abs=0.02)
    assert np.allclose(ep.actions[:, 1:], [0.5, 0.0])
    assert [ep.info(t + 1)["line_index"] for t in range(10)] == list(range(5, 15))
    assert ep.meta["label"] == "line" and ep.meta["track"] == "g-track-1"
    assert ep.truncations[-1] and not ep.truncations[0]


def test_relabel_refuses_what_it_cannot_register(tmp_path) -> None:
    scenes = _scenes(6)
    acts = np.zeros((5, 3), np.float32)
    _write(tmp_path / "ref", scenes, acts, [100.0] * 6, "g-track-2")
    _write(tmp_path / "student", scenes, acts, [50.0] * 6, "g-track-1")

    def refuses(source: str, out: str, match: str) -> None:
        with pytest.raises(RelabelError, match=match):
            relabel_dataset(tmp_path / source, tmp_path / "ref", tmp_path / out,
                            LineTeacherConfig())

    refuses("student", "out", "no episode on track 'g-track-1'.*g-track-2")
    _write(tmp_path / "other", scenes, acts, [50.0] * 6, "g-track-2", game="other-game")
    refuses("other", "out", "same game")
    refuses("student", "student", "must not be the dataset")
    _write(tmp_path / "sim", scenes, acts, [50.0] * 6, "g-track-2", source="sim")
    refuses("sim", "out", "screen recordings")
    assert not (tmp_path / "out").exists()  # each refused before anything was written


def test_relabel_command_uses_the_profile_and_names_a_missing_section(tmp_path, capsys) -> None:
    from pixeldrive.cli import main

    scenes = _scenes(12)
    acts = np.tile(np.array([0.3, 0.9, 0.0], np.float32), (11, 1))
    _write(tmp_path / "ref", scenes, acts, [100.0] * 12, "g-track-1")
    _write(tmp_path / "student", scenes, np.zeros((11, 3), np.float32), [0.0] * 12,
           "g-track-1")
    assert main(["dataset", "relabel", str(tmp_path / "student"), "--reference",
                 str(tmp_path / "ref"), "--out", str(tmp_path / "out")]) == 0
    ep = Dataset(tmp_path / "out")[0]
    # the torcs profile's teacher: the robot's steer (on its own frames, no correction) and,
    # standing still against a target of 0.6 * 100 km/h, full throttle
    assert np.allclose(ep.actions, [0.3, 1.0, 0.0], atol=1e-3)
    capsys.readouterr()
    assert main(["dataset", "relabel", str(tmp_path / "student"), "--reference",
                 str(tmp_path / "ref"), "--out", str(tmp_path / "out2"), "--game",
                 "pixeldrive"]) == 2
    printed = capsys.readouterr()
    out = " ".join((printed.out + printed.err).split())
    assert "no line_teacher section" in out and "pixeldrive" in out


def test_tracking_moves_the_window_on_by_the_cars_speed() -> None:
    """A car three times as fast as the reference passes three reference frames a step: the
    window, one frame wide past the prediction, finds each only if moved on by the speeds."""
    ref = _reference(40, speed=50.0)
    cfg = LineTeacherConfig(window_back=0, window_ahead=1, relocate_every=1000)
    teacher = LineTeacher(ref, cfg, static=np.zeros((H, W), bool))
    order = list(range(2, 38, 3))
    frames = [ref.frames[k] for k in order]
    assert [m.index for m in teacher.track(frames, [150.0] * len(order))] == order
    # at the reference's own speed, one frame a step: the window falls behind
    assert [m.index for m in teacher.track(frames, [50.0] * len(order))] != order


def test_an_episode_is_kept_from_where_the_teacher_found_the_car_to_where_it_lost_it() -> None:
    low, high = 0.001, 0.02
    # unmatched on the grid (0-3), a blip of two badly matched frames (10-11), lost from 22 on
    costs = [high] * 4 + [low] * 6 + [high] * 2 + [low] * 10 + [high] * 6
    # windows of 5: the first whose median is low starts at 2 ([h, h, l, l, l]), its first low
    # step is 4; the next whose median is high starts at 20 ([l, l, h, h, h]), its first high
    # step is 22
    assert matched_steps(costs, 0.01, 5) == (4, 22)
    assert matched_steps(costs, 0.05, 5) == (0, len(costs))  # never above: all kept
    assert matched_steps(costs, None, 5) == (0, len(costs))  # no threshold: never cut
    assert matched_steps(costs, 0.01, 1) == (4, 10)  # a window of one cuts at the blip
    assert matched_steps([high] * 10, 0.01, 5) == (0, 0)  # never found: nothing kept
    assert matched_steps([high] * 3, 0.01, 5) == (0, 0)  # short and lost
    assert matched_steps([low] * 3, 0.01, 5) == (0, 3)


def test_relabel_keeps_the_steps_where_the_teacher_knew_the_place(tmp_path) -> None:
    scenes = _scenes(30)
    acts = np.tile(np.array([0.1, 0.9, 0.0], np.float32), (29, 1))
    _write(tmp_path / "ref", scenes, acts, [120.0] * 30, "g-track-1")
    # 2 frames of a grid slot the robot never saw, places 5..15 on the line, then 6 frames of
    # somewhere it never drove
    elsewhere = _scenes(10, seed=99)
    student = np.concatenate([elsewhere[8:], np.stack([_moved(scenes[k], 0.05, 0.0)
                                                       for k in range(5, 16)]), elsewhere[:6]])
    _write(tmp_path / "student", student, np.zeros((18, 3), np.float32), [72.0] * 19,
           "g-track-1")
    # another drive, never found, is left out
    with DatasetWriter(tmp_path / "student", source="screen", game_profile="torcs") as w:
        w.begin_episode(elsewhere[0], {"hud": {"speed": 50.0}}, meta={"track": "g-track-1"})
        for t in range(1, 8):
            w.add_step(np.zeros(3, np.float32), 0.0, False, t == 7, elsewhere[t],
                       {"hud": {"speed": 50.0}})
        w.end_episode()
    plain = relabel_dataset(tmp_path / "student", tmp_path / "ref", tmp_path / "all",
                            LineTeacherConfig())
    costs = [Dataset(tmp_path / "all")[0].info(t + 1)["line_cost"] for t in range(18)]
    on, off = max(costs[2:13]), min(costs[:2] + costs[13:])
    assert (plain.episodes, plain.steps, plain.lost_steps) == (2, 25, 0) and off > 4 * on
    s = relabel_dataset(tmp_path / "student", tmp_path / "ref", tmp_path / "cut",
                        LineTeacherConfig(lost_cost=(on * off) ** 0.5, lost_steps=3))
    # steps 2-12 act on the frames of the line: kept, the rest left out
    assert (s.episodes, s.steps, s.lost_steps, s.lost_episodes) == (1, 11, 14, 2)
    ep = Dataset(tmp_path / "cut")[0]
    assert ep.steps == 11 and np.array_equal(ep.frames, student[2:14])
    assert [ep.info(t + 1)["line_index"] for t in range(11)] == list(range(5, 16))
    assert ep.meta["first_step"] == 2
    assert ep.truncations[-1] and not ep.terminations.any()
    assert ep.info(11)["termination"] == "teacher_lost"
