"""Build a game's HUD glyph sets from labelled crops.

    python scripts/learn_hud_glyphs.py [--game torcs] [--data tests/data/torcs_hud]
        [--train-tracks a-speedway,g-track-1/bumper-a]

The data folder holds `crops.npz` (one array of RGB crops per HUD field, named after the field)
and `labels.json` (per field the text each crop shows, and `<field>_track`: where it was
recorded). Glyphs are learned from the crops of `--train-tracks` only, so the crops of the other
recordings stay held out for tests/reward/test_hud.py. Each set is written where the profile's
`hud.<field>.glyphs` points.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pixeldrive.games import games_dir, load_profile
from pixeldrive.reward.hud import HudField, learn_glyphs, read_text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--game", default="torcs")
    parser.add_argument("--data", default="tests/data/torcs_hud")
    parser.add_argument("--train-tracks", default="a-speedway,g-track-1/bumper-a",
                        help="the recordings (labels.json's <field>_track) to learn from")
    args = parser.parse_args()
    profile = load_profile(args.game)
    data = np.load(Path(args.data) / "crops.npz")
    labels = json.loads((Path(args.data) / "labels.json").read_text())
    for name, cfg in profile.hud.items():
        hud = HudField((0, 0, cfg.region[2], cfg.region[3]), tuple(cfg.ink), cfg.tolerance)
        crops, texts, tracks = data[name], labels[name], labels[f"{name}_track"]
        train = [i for i, t in enumerate(tracks) if t in args.train_tracks.split(",")]
        glyphs = learn_glyphs([crops[i] for i in train], [texts[i] for i in train], hud)
        out = Path(cfg.glyphs) if Path(cfg.glyphs).is_absolute() else games_dir() / cfg.glyphs
        out.parent.mkdir(parents=True, exist_ok=True)
        glyphs.save(out)
        held = [i for i in range(len(texts)) if i not in set(train)]
        right = sum(read_text(crops[i], hud, glyphs) == texts[i].replace(" ", "") for i in held)
        print(f"{name}: {len(glyphs.chars)} glyphs from {len(train)} crops -> {out}; "
              f"held out: {right}/{len(held)} right")


if __name__ == "__main__":
    main()
