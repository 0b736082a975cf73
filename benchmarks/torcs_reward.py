"""The pixel reward on TORCS: off-tarmac F1 on labelled frames, pixel speed against the HUD.

Off-road: the profile's `reward.surface` detector (patches, model fitted by
scripts/fit_surface.py on the tune tracks) on the frames of tests/data/torcs_offroad labelled
by eye; precision, recall and F1 on the held-out tracks (`--held-out`, default g-track-3,
whose frames the model never saw), and, to show how far it carries, leave-one-track-out: a
model refitted on all other tracks, scored on each track in turn.

Speed, from the HUD: the estimator with the profile's HUD reader (`HudSpeed`) on the
hand-labelled speed read-outs of tests/data/torcs_hud from recordings its glyphs were not
learned from: Spearman rho and exact readings against the labels.

Speed, from motion: with `--recordings` (npz files from scripts/record_torcs_drive.py), the estimator's
pixel-change speed (`PixelChangeSpeed` with the profile's `reward.options` camera and mask,
uncalibrated: the Spearman ρ needs no calibration) against the HUD's km/h on every frame
where the HUD was read.

    python benchmarks/torcs_reward.py [--held-out g-track-3] [--recordings A.npz B.npz]

Writes benchmarks/results/torcs_reward.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from host import host

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pixeldrive.checkpoint import atomic_write_text  # noqa: E402
from pixeldrive.games import load_profile  # noqa: E402
from pixeldrive.reward.scoring import prf, spearman  # noqa: E402
from pixeldrive.reward.surface import (  # noqa: E402
    SurfaceDetector,
    features_of,
    fit_surface,
    load_labelled,
)

DATA_DIR = Path(__file__).resolve().parents[1] / "tests" / "data" / "torcs_offroad"
HUD_DIR = DATA_DIR.parent / "torcs_hud"
# the recordings scripts/learn_hud_glyphs.py learned the shipped glyphs from (not scored)
HUD_TRAIN_TRACKS = ("a-speedway", "g-track-1/bumper-a")
TARGETS = {"offroad_f1": 0.9, "speed_spearman": 0.95}


def offroad(held_out: list[str], data: Path, game: str = "torcs-chase") -> dict:
    surface = load_profile(game).reward.surface
    if surface is None:
        raise SystemExit(f"profile {game} has no reward.surface to score")
    detector = SurfaceDetector(**surface)
    frames, rows = load_labelled(data)
    tracks = np.array([r["track"] for r in rows])
    truth = np.array([r["off_road"] for r in rows])
    feats = features_of(frames, surface["patches"], detector.work_width)
    prob = detector.model.probability(feats)  # type: ignore[union-attr]
    pred = prob > detector.threshold
    held = np.isin(tracks, held_out)
    out = {"game": game, "frames": len(rows), "off_frames": int(truth.sum()),
           "tracks": {t: int((tracks == t).sum()) for t in sorted(set(tracks))},
           "held_out_tracks": held_out, "held_out": prf(pred[held], truth[held]),
           "tune": prf(pred[~held], truth[~held]), "leave_one_track_out": {}}
    for t in sorted(set(tracks)):
        m = fit_surface(feats[tracks != t], truth[tracks != t])
        p = m.probability(feats[tracks == t]) > detector.threshold
        out["leave_one_track_out"][t] = prf(p, truth[tracks == t])
    return out


def speed(recordings: list[str]) -> dict:
    from pixeldrive.reward import RewardEstimator

    options = dict(load_profile("torcs-chase").reward.options)
    options["speed_calibration"] = None
    out: dict = {"options": {k: v for k, v in options.items() if k != "speed_calibration"},
                 "recordings": {}}
    est_all, hud_all = [], []
    for path in recordings:
        data = np.load(path)
        frames, hud, ep = data["frames"], data["hud_speed"], data["episode"]
        est = RewardEstimator(**options)
        got = []
        t0 = time.monotonic()
        for i in range(len(frames)):
            if i == 0 or ep[i] != ep[i - 1]:
                est.reset()
            est.update(frames[i])
            got.append(est.last_speed.speed * 3.6)  # type: ignore[union-attr]
        v = np.array(got)
        ok = hud >= 0
        rho = spearman(v[ok], hud[ok])
        out["recordings"][Path(path).stem] = {
            "track": str(data["track"]), "frames": int(ok.sum()),
            "hud_kmh_range": [float(hud[ok].min()), float(hud[ok].max())],
            "spearman": rho, "ms_per_frame": 1000 * (time.monotonic() - t0) / len(frames)}
        est_all.append(v[ok])
        hud_all.append(hud[ok])
        print(f"speed {Path(path).stem}: rho {rho:.3f} over {ok.sum()} frames "
              f"({hud[ok].min():.0f}-{hud[ok].max():.0f} km/h)")
    out["spearman"] = spearman(np.concatenate(est_all), np.concatenate(hud_all))
    return out


def hud_speed(data: Path, train_tracks: tuple[str, ...]) -> dict:
    """The estimator's speed where the profile has a HUD read-out, on the labelled speed
    crops of the recordings its glyphs were not learned from: each crop pasted into a blank
    frame where the profile's region is, two frames per crop (the estimator needs a first)."""
    from pixeldrive.reward.hud import HudReader
    from pixeldrive.reward.sources import make_reward_source

    profile = load_profile("torcs")
    reader = HudReader.from_profile(profile)
    crops = np.load(data / "crops.npz")["speed"]
    labels = json.loads((data / "labels.json").read_text())
    x, y, w, h = reader.fields["speed"].region
    held = [i for i, t in enumerate(labels["speed_track"]) if t not in train_tracks]
    got, truth = [], []
    source = make_reward_source(profile.reward.model_copy(update={"source": "estimator"}),
                                hud=reader)
    t0 = time.monotonic()
    for i in held:
        frame = np.zeros((480, 640, 3), np.uint8)
        frame[y:y + h, x:x + w] = crops[i]
        source.reset()  # each crop its own episode
        source(frame)
        got.append(3.6 * source(frame).info["speed"])
        truth.append(float(labels["speed"][i]))
    v, t = np.array(got), np.array(truth)
    return {"frames": len(held), "tracks": sorted({labels["speed_track"][i] for i in held}),
            "truth_kmh_range": [float(t.min()), float(t.max())],
            "exact": float(np.mean(np.abs(v - t) < 0.5)), "spearman": spearman(v, t),
            "ms_per_frame": 1000 * (time.monotonic() - t0) / max(1, 2 * len(held))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--held-out", default="g-track-3",
                    help="comma-separated tracks the surface model was not fitted on")
    ap.add_argument("--game", default="torcs-chase",
                    help="the profile whose reward.surface is scored (torcs: the bumper view, "
                         "with --data tests/data/torcs_offroad_bumper)")
    ap.add_argument("--data", default=str(DATA_DIR))
    ap.add_argument("--hud-data", default=str(HUD_DIR),
                    help="labelled HUD crops (crops.npz, labels.json) for the read-out speed")
    ap.add_argument("--recordings", nargs="*", default=[],
                    help="drives recorded by scripts/record_torcs_drive.py, for the speed")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" /
                                         "torcs_reward.json"))
    args = ap.parse_args()
    results: dict = {"benchmark": "torcs_reward", "machine": host(), "targets": TARGETS}
    r = offroad(args.held_out.split(","), Path(args.data), args.game)
    results["offroad"] = r
    h = r["held_out"]
    print(f"off-road in {args.game}, held out ({', '.join(r['held_out_tracks'])}, "
          f"{h['positives']} of {sum(r['tracks'][t] for t in r['held_out_tracks'])} frames off): precision "
          f"{h['precision']:.3f} recall {h['recall']:.3f} F1 {h['f1']:.3f} (target >= "
          f"{TARGETS['offroad_f1']}); tune tracks F1 {r['tune']['f1']:.3f}")
    for t, s in r["leave_one_track_out"].items():
        print(f"  leave {t} out: F1 {s['f1']:.3f} ({r['tracks'][t]} frames)")
    hs = hud_speed(Path(args.hud_data), HUD_TRAIN_TRACKS)
    results["hud_speed"] = hs
    print(f"speed from the HUD read-out (estimator, {hs['frames']} hand-labelled frames of "
          f"{', '.join(hs['tracks'])}, {hs['truth_kmh_range'][0]:.0f}-"
          f"{hs['truth_kmh_range'][1]:.0f} km/h): Spearman rho {hs['spearman']:.4f}, exact "
          f"{100 * hs['exact']:.1f} % (target rho >= {TARGETS['speed_spearman']})")
    if args.recordings:
        results["speed"] = speed(args.recordings)
        print(f"speed Spearman rho, all recordings: {results['speed']['spearman']:.3f} "
              f"(target >= {TARGETS['speed_spearman']})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps(results, indent=1) + "\n")
    print(f"-> {out}")


if __name__ == "__main__":
    main()
