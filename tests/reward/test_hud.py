"""The HUD reader on labelled TORCS crops it did not learn from (another track)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pixeldrive.games import load_profile
from pixeldrive.reward.hud import HudField, HudReader, learn_glyphs, read_text, segment

DATA = Path(__file__).resolve().parents[1] / "data" / "torcs_hud"
# the shipped glyph sets were learned from these recordings' crops only
TRAIN_TRACKS = ("a-speedway", "g-track-1/bumper-a")


@pytest.fixture(scope="module")
def data() -> tuple[dict[str, np.ndarray], dict]:
    crops = dict(np.load(DATA / "crops.npz"))
    return crops, json.loads((DATA / "labels.json").read_text())


@pytest.mark.parametrize("name", ["speed", "lap"])
def test_held_out_readouts_are_read_right(data: tuple, name: str) -> None:
    crops, labels = data
    reader = HudReader.from_profile(load_profile("torcs"), [name])
    field = reader.fields[name]
    held = [i for i, t in enumerate(labels[f"{name}_track"]) if t not in TRAIN_TRACKS]
    assert len(held) >= (500 if name == "speed" else 60)
    right = 0
    for i in held:
        # Paste the crop into a blank frame where the profile says the field is.
        frame = np.zeros((480, 640, 3), np.uint8)
        x, y, w, h = field.region
        frame[y:y + h, x:x + w] = crops[name][i]
        want = int(labels[name][i].split("/")[0])
        right += reader.read_field(name, frame) == want
    assert right / len(held) >= 0.99


def test_glyphs_learned_from_a_few_crops_read_others(data: tuple) -> None:
    crops, labels = data
    hud = HudField((0, 0, 50, 24), (0, 0, 255))
    texts = labels["speed"]
    # One crop per distinct reading among the first 120: a handful of examples per digit.
    seen: dict[str, int] = {}
    for i, t in enumerate(texts[:120]):
        seen.setdefault(t, i)
    glyphs = learn_glyphs([crops["speed"][i] for i in seen.values()], list(seen), hud)
    rest = range(120, len(texts))
    right = sum(read_text(crops["speed"][i], hud, glyphs) == texts[i] for i in rest)
    assert right / len(rest) >= 0.97


def test_segments_split_touching_columns_into_glyphs_and_blank_reads_none(data: tuple) -> None:
    crops, labels = data
    hud = HudField((0, 0, 50, 24), (0, 0, 255))
    i = labels["speed"].index("188") if "188" in labels["speed"] else labels["speed"].index("111")
    assert len(segment(hud.mask(crops["speed"][i]))) == 3
    reader = HudReader.from_profile(load_profile("torcs"))
    assert reader.read(np.zeros((480, 640, 3), np.uint8)) == {"speed": None, "lap": None}


def test_unknown_field_is_named() -> None:
    with pytest.raises(ValueError, match="no HUD field rpm"):
        HudReader.from_profile(load_profile("torcs"), ["rpm"])


def test_the_estimator_takes_its_speed_from_the_profiles_hud(data: tuple) -> None:
    from pixeldrive.games import RewardConfig
    from pixeldrive.reward.sources import make_reward_source

    crops, labels = data
    reader = HudReader.from_profile(load_profile("torcs"))
    i = next(k for k, t in enumerate(labels["speed"]) if int(t) > 100)
    frame = np.zeros((480, 640, 3), np.uint8)
    x, y, w, h = reader.fields["speed"].region
    frame[y:y + h, x:x + w] = crops["speed"][i]
    cfg = RewardConfig(source="estimator")
    source = make_reward_source(cfg, hud=reader)
    source.reset()
    source(frame)
    info = source(frame).info
    # a still picture moves nothing: only the read-out can say it goes this fast
    assert info["speed"] == pytest.approx(int(labels["speed"][i]) / 3.6)
    blank = make_reward_source(cfg)
    blank.reset()
    blank(frame)
    assert blank(frame).info["speed"] < 1.0, "without the HUD: the picture's motion"
