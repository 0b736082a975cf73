"""How well the pixel reward estimator reads the sim's ground truth.

The sim's expert drives with noise (a wandering steer, drifts off the road, hard stops) on
tracks the estimator was not developed on (seeds 5000–5009 by default; development used
seeds 0–99). Every step is rendered through three views and each goes to its own
`RewardEstimator`:

- clean: the chase camera at 128×128, as `pixeldrive/Race-v0` shows it;
- jitter: the same frames with an independent random contrast (×0.6–1.4) and brightness
  (±40) on every frame;
- height3: a chase camera 3.0 m high instead of 4.0 m, the estimator told that geometry.

Reported per view: Spearman ρ of estimated against true speed; lateral offset MAE (road
half-widths) and heading MAE (degrees) over the frames where the lane fit is confident,
and the share of on-road frames that are confident; Pearson r of estimated against true
reward (the TORCS formula, −20 when off the road or stuck by the rules below, as Race-v0
gives on the step that ends there), over all frames and over the frames that are on the
road and moving by both; precision, recall and F1 of off-road detection (off the road for
`--offroad-frames` frames in a row) and of stuck detection (under 1 m/s for
`--stuck-frames` frames in a row), truth and estimate alike.

    python benchmarks/reward_accuracy.py [--seeds 5000-5009] [--steps 300] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from host import host

from pixeldrive.reward import PinholeCamera, RewardEstimator
from pixeldrive.reward.calibrate import drive, jitter, seed_range
from pixeldrive.reward.scoring import prf, spearman
from pixeldrive.sim import CameraSpec

TARGETS = {"speed_spearman": 0.95, "offset_mae": 0.10, "confident_share": 0.90,
           "heading_mae_deg": 3.0, "reward_pearson": 0.9, "offroad_f1": 0.95,
           "stuck_f1": 0.95}


def runs(flags: np.ndarray, episodes: np.ndarray, n: int) -> np.ndarray:
    """True where `flags` has held for n frames in a row within the episode."""
    out = np.zeros(len(flags), bool)
    count = 0
    for i in range(len(flags)):
        if i and episodes[i] != episodes[i - 1]:
            count = 0
        count = count + 1 if flags[i] else 0
        out[i] = count >= n
    return out


def torcs(speed, angle, track_pos, unit=10.0):
    v = speed / unit
    return v * np.cos(angle) - np.abs(v * np.sin(angle)) - v * np.abs(track_pos)


def score(rows: dict[str, np.ndarray], stuck_frames: int, offroad_frames: int) -> dict:
    ep = rows["episode"]
    true_off = runs(rows["off_track"], ep, offroad_frames)
    true_stuck = runs(rows["speed"] < 1.0, ep, stuck_frames)
    true_reward = np.where(true_off, -20.0, np.where(true_stuck, -20.0, torcs(
        rows["speed"], rows["angle"], rows["track_pos"])))
    on = ~rows["off_track"]
    conf = rows["est_conf"] >= 0.5
    c = conf
    ang_err = np.degrees(np.abs(np.remainder(rows["est_angle"] - rows["angle"] + math.pi,
                                             2 * math.pi) - math.pi))
    off_err = np.abs(rows["est_track_pos"] - rows["track_pos"])
    on_rw = on & ~true_off & ~rows["est_off_road"] & ~true_stuck & ~rows["est_stuck"]
    return {
        "frames": int(len(ep)), "episodes": int(len(np.unique(ep))),
        "on_road_frames": int(on.sum()),
        "speed_spearman": spearman(rows["est_speed"], rows["speed"]),
        "speed_mae_m_s": float(np.mean(np.abs(rows["est_speed"] - rows["speed"]))),
        "offset_mae": float(off_err[c].mean()),
        "offset_mae_on_road": float(off_err[c & on].mean()),
        "offset_p95": float(np.percentile(off_err[c], 95)),
        "confident_share": float(np.mean(conf[on])),
        "confident_share_off_road": float(np.mean(conf[~on])) if (~on).any() else None,
        "heading_mae_deg": float(ang_err[c].mean()),
        "heading_mae_deg_on_road": float(ang_err[c & on].mean()),
        "reward_pearson": float(np.corrcoef(rows["est_reward"], true_reward)[0, 1]),
        "reward_pearson_on_road": float(np.corrcoef(rows["est_reward"][on_rw],
                                                    true_reward[on_rw])[0, 1]),
        "offroad": prf(rows["est_off_road"], true_off),
        "stuck": prf(rows["est_stuck"], true_stuck),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=seed_range, default=seed_range("5000-5009"))
    p.add_argument("--steps", type=int, default=300, help="steps driven per track")
    p.add_argument("--stuck-frames", type=int, default=20)
    p.add_argument("--offroad-frames", type=int, default=1)
    p.add_argument("--seed", type=int, default=0, help="seed of the driver's noise")
    p.add_argument("--difficulty", default="normal", choices=("easy", "normal", "hard"))
    p.add_argument("--views", default="clean,jitter,height3")
    p.add_argument("--out", default=str(Path(__file__).parent / "results" /
                                        "reward_accuracy.json"))
    args = p.parse_args()
    machine = host()  # before the run: its load figure is the machine's, not ours
    views = args.views.split(",")
    rng = np.random.default_rng(args.seed)
    jrng = np.random.default_rng(args.seed + 1)
    cameras = {"chase": CameraSpec.preset("chase")}
    if "height3" in views:
        cameras["height3"] = CameraSpec(height=3.0)
    common = dict(stuck_frames=args.stuck_frames, offroad_frames=args.offroad_frames)
    estimators = {
        "clean": RewardEstimator(**common),
        "jitter": RewardEstimator(**common),
        "height3": RewardEstimator(camera=PinholeCamera(height=3.0), **common),
    }
    estimators = {k: v for k, v in estimators.items() if k in views}
    source = {"clean": "chase", "jitter": "chase", "height3": "height3"}
    keys = ("speed", "angle", "track_pos", "off_track", "episode")
    truth: dict[str, list] = {k: [] for k in keys}
    est: dict[str, dict[str, list]] = {v: {} for v in estimators}
    spent = dict.fromkeys(estimators, 0.0)
    t0 = time.perf_counter()
    for frames, t, new in drive(args.seeds, cameras, args.steps, rng, args.difficulty):
        for k in keys:
            truth[k].append(getattr(t, k))
        for name, e in estimators.items():
            frame = frames[source[name]]
            if name == "jitter":
                frame = jitter(frame, jrng)
            t1 = time.perf_counter()
            if new:
                e.reset()
            out = e.update(frame)
            spent[name] += time.perf_counter() - t1
            for field in ("speed", "track_pos", "angle", "confidence", "reward", "off_road",
                          "stuck"):
                est[name].setdefault(field, []).append(getattr(out, field))
    wall = time.perf_counter() - t0
    base = {k: np.asarray(v) for k, v in truth.items()}
    results = {}
    for name in estimators:
        rows = dict(base)
        e = {k: np.asarray(v) for k, v in est[name].items()}
        rows.update(est_speed=e["speed"], est_track_pos=e["track_pos"], est_angle=e["angle"],
                    est_conf=e["confidence"], est_reward=e["reward"],
                    est_off_road=e["off_road"].astype(bool), est_stuck=e["stuck"].astype(bool))
        results[name] = score(rows, args.stuck_frames, args.offroad_frames)
        results[name]["ms_per_frame"] = 1e3 * spent[name] / len(base["episode"])
    report = {
        "seeds": args.seeds, "steps_per_track": args.steps, "difficulty": args.difficulty,
        "stuck_frames": args.stuck_frames, "offroad_frames": args.offroad_frames,
        "targets": TARGETS, "views": results, "wall_s": wall,
        "machine": machine,
    }
    if "clean" in results:
        report["drop_vs_clean"] = {
            name: {k: results["clean"][k] - results[name][k] if k in (
                "speed_spearman", "confident_share", "reward_pearson") else
                results[name][k] - results["clean"][k] for k in (
                "speed_spearman", "offset_mae", "confident_share", "heading_mae_deg",
                "reward_pearson")}
            for name in results if name != "clean"}
    print_report(report)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"written to {out}")
    return 0


def print_report(report: dict) -> None:
    tg = report["targets"]
    print(f"tracks {report['seeds'][0]}–{report['seeds'][-1]}, {report['steps_per_track']} "
          f"steps each, {report['wall_s']:.0f} s")
    head = f"{'':28}" + "".join(f"{v:>12}" for v in report["views"]) + f"{'target':>12}"
    print(head)

    def line(label: str, get, target: str) -> None:
        vals = "".join(f"{get(r):>12.3f}" for r in report["views"].values())
        print(f"{label:28}{vals}{target:>12}")

    line("speed Spearman rho", lambda r: r["speed_spearman"], f">= {tg['speed_spearman']}")
    line("speed MAE (m/s)", lambda r: r["speed_mae_m_s"], "")
    line("offset MAE (half widths)", lambda r: r["offset_mae"], f"<= {tg['offset_mae']}")
    line("confident share, on road", lambda r: r["confident_share"],
         f">= {tg['confident_share']}")
    line("heading MAE (deg)", lambda r: r["heading_mae_deg"], f"<= {tg['heading_mae_deg']}")
    line("reward Pearson r", lambda r: r["reward_pearson"], f">= {tg['reward_pearson']}")
    line("reward r, on-road frames", lambda r: r["reward_pearson_on_road"], "")
    line("off-road precision", lambda r: r["offroad"]["precision"], "")
    line("off-road recall", lambda r: r["offroad"]["recall"], "")
    line("off-road F1", lambda r: r["offroad"]["f1"], f">= {tg['offroad_f1']}")
    line("stuck precision", lambda r: r["stuck"]["precision"], "")
    line("stuck recall", lambda r: r["stuck"]["recall"], "")
    line("stuck F1", lambda r: r["stuck"]["f1"], f">= {tg['stuck_f1']}")
    line("ms per frame", lambda r: r["ms_per_frame"], "")
    r0 = next(iter(report["views"].values()))
    print(f"frames {r0['frames']} ({r0['on_road_frames']} on road), episodes {r0['episodes']}, "
          f"off-road frames {r0['offroad']['positives']}, stuck frames "
          f"{r0['stuck']['positives']}")


if __name__ == "__main__":
    raise SystemExit(main())
