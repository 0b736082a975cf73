"""Fit a game's off-tarmac model on frames labelled by eye, from the tracks it is tuned on.

Reads the labelled frames (tests/data/torcs_offroad: frames.npz and labels.json, made by
scripts/torcs_offroad_data.py), the patches and working width from the profile's
`reward.surface`, fits the logistic `SurfaceModel` on the frames of `--tune` tracks and
writes it where the profile's `model` points. Frames of other tracks are left for
benchmarks/torcs_reward.py to score.

    python scripts/fit_surface.py --game torcs --tune g-track-1,e-track-2,e-track-3
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pixeldrive.games import games_dir  # noqa: E402
from pixeldrive.reward.surface import features_of, fit_surface, load_labelled  # noqa: E402

DATA_DIR = Path(__file__).resolve().parents[1] / "tests" / "data" / "torcs_offroad"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--game", default="torcs-chase", help="a shipped profile with reward.surface")
    ap.add_argument("--tune", default="g-track-1,e-track-2,e-track-3",
                    help="the tracks whose labelled frames the model is fitted on")
    ap.add_argument("--data", default=str(DATA_DIR))
    ap.add_argument("--l2", type=float, default=0.05)
    args = ap.parse_args()
    # the raw YAML: the profile itself only validates once its model exists
    raw = yaml.safe_load((games_dir() / f"{args.game}.yaml").read_text())
    surface = (raw.get("reward") or {}).get("surface")
    if not surface:
        raise SystemExit(f"profile {args.game} has no reward.surface (patches, model)")
    frames, rows = load_labelled(args.data)
    tune = set(args.tune.split(","))
    pick = [i for i, r in enumerate(rows) if r["track"] in tune]
    if not pick:
        raise SystemExit(f"no labelled frames from {sorted(tune)}")
    x = features_of(frames[pick], surface["patches"], int(surface.get("work_width", 96)))
    y = [rows[i]["off_road"] for i in pick]
    model = fit_surface(x, y, l2=args.l2)
    out = games_dir() / surface["model"]
    model.save(out)
    print(f"fitted on {len(pick)} frames ({sum(y)} off) of {', '.join(sorted(tune))} -> {out}")


if __name__ == "__main__":
    main()
