"""The generated tracks and the expert on them: length, curvature, lap time, corner vs straight.

    python benchmarks/expert_laps.py [--seeds 0-19] [--difficulty normal] [--brake-floor 0.047]

Prints one row per track and writes benchmarks/results/expert_laps_<difficulty>.json; the
figures in docs/tracks.md come from this script.

`--brake-floor F` also drives every track with the expert's brake never under F and its
throttle scaled by 1 - brake: an actor whose brake rests at the saturation penalty's floor
(sigmoid(-3) = 0.047) with `network.brake_releases_throttle`. It prints what that costs in
mean speed, side by side with the expert as it is, and writes
expert_laps_<difficulty>_brake-floor.json instead.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pixeldrive.sim import Expert, RaceSim, get_track
from pixeldrive.sim.seeds import parse_seed_list


def drive(track, brake_floor: float = 0.0) -> dict:
    sim, ex = RaceSim(track), Expert(track)
    speed_at = np.zeros(track.n)
    max_brake, off = 0.0, 0.0
    while sim.laps < 1 and sim.time < 400:
        steer, accel, brake = ex.act(sim)
        if brake_floor:
            brake = max(brake, brake_floor)
            accel *= 1.0 - brake
        sim.step(steer, accel, brake)
        max_brake = max(max_brake, brake)
        off = max(off, abs(sim.track_pos))
        speed_at[sim._index] = sim.car.speed
    apex = int(np.abs(track.curvature).argmax())
    win = [(apex + k) % track.n for k in range(-6, 7)]
    driven = speed_at[speed_at > 0]
    tight = [r for _, r in track.corners(60) if r <= 25]
    return {
        "track": track.name, "length_m": round(track.length, 1),
        "min_radius_m": round(track.min_radius, 1), "corners_r_le_25m": len(tight),
        "completed": bool(sim.laps >= 1 and off <= 1.0),
        "lap_time_s": round(sim.lap_times[0], 2) if sim.lap_times else None,
        "mean_speed_kmh": round(float(driven.mean()) * 3.6, 1),
        "straight_speed_kmh": round(float(np.percentile(driven, 95)) * 3.6, 1),
        "tightest_corner_kmh": round(float(speed_at[win][speed_at[win] > 0].min()) * 3.6, 1),
        "max_brake": round(max_brake, 2), "max_abs_track_pos": round(off, 3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument("--difficulty", default="normal", choices=("easy", "normal", "hard"))
    ap.add_argument("--brake-floor", type=float, default=0.0, metavar="F",
                    help="also drive with the brake never under F, the throttle scaled by "
                         "1 - brake, and compare mean speeds (e.g. 0.047)")
    args = ap.parse_args()
    if not 0.0 <= args.brake_floor < 1.0:
        raise SystemExit(f"--brake-floor must be in [0, 1), got {args.brake_floor}")
    tracks = [get_track(s, args.difficulty) for s in parse_seed_list(args.seeds)]
    rows = [drive(t) for t in tracks]
    keys = list(rows[0])
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(str(r[k]) for k in keys))
    ratio = [r["tightest_corner_kmh"] / r["straight_speed_kmh"] for r in rows]
    summary = {
        "difficulty": args.difficulty, "tracks": len(rows),
        "completed": sum(r["completed"] for r in rows),
        "length_m": [min(r["length_m"] for r in rows), max(r["length_m"] for r in rows)],
        "min_radius_m": [min(r["min_radius_m"] for r in rows),
                         max(r["min_radius_m"] for r in rows)],
        "lap_time_s": [min(r["lap_time_s"] or 0 for r in rows),
                       max(r["lap_time_s"] or 0 for r in rows)],
        "corner_over_straight_speed": [round(min(ratio), 3), round(max(ratio), 3)],
    }
    name = f"expert_laps_{args.difficulty}"
    if args.brake_floor:
        floored = [drive(t, args.brake_floor) for t in tracks]
        cost = [f["mean_speed_kmh"] / r["mean_speed_kmh"] for f, r in zip(floored, rows,
                                                                          strict=True)]
        for r, f, c in zip(rows, floored, cost, strict=True):
            r.update(floor_mean_speed_kmh=f["mean_speed_kmh"], floor_completed=f["completed"],
                     floor_over_expert=round(c, 4))
            print(f"{r['track']}: {r['mean_speed_kmh']} km/h, with the floor "
                  f"{f['mean_speed_kmh']} km/h ({c:.3f})")
        summary.update(brake_floor=args.brake_floor,
                       floor_completed=sum(f["completed"] for f in floored),
                       floor_over_expert=[round(min(cost), 4), round(float(np.mean(cost)), 4),
                                          round(max(cost), 4)])  # min, mean, max
        name += "_brake-floor"
    print(json.dumps(summary))
    out = Path(f"benchmarks/results/{name}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"summary": summary, "tracks": rows}, indent=1))


if __name__ == "__main__":
    main()
