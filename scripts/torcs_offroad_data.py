"""Label TORCS frames on / off the tarmac by eye, and pack them small for the tests.

`sheet` draws a contact sheet of a recording (from scripts/record_torcs_drive.py): every
STEP-th frame with its index, to look at in an image viewer. Write what you see as a label
file, one range per line, `FIRST-LAST[/STEP] on|off|skip` (off: the car's wheels on grass,
sand or gravel, or the car pressed against a wall; skip: cannot tell). `pack` turns
recordings and their label files into tests/data/torcs_offroad: frames.npz (the labelled
frames, downscaled) and labels.json (track, recording, index and label of each).

    python scripts/torcs_offroad_data.py sheet /tmp/g1-human.npz --start 0 --step 6 \\
        --out /tmp/sheet.png
    python scripts/torcs_offroad_data.py pack /tmp/g1-human.npz:/tmp/g1-human.txt:6 ... \\
        --robot /tmp/g1-robot.npz:15
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

OUT_DIR = Path(__file__).resolve().parents[1] / "tests" / "data" / "torcs_offroad"


def parse_labels(text: str, step: int) -> dict[int, bool]:
    """Frame index → off the tarmac, from `FIRST-LAST[/STEP] on|off|skip` lines."""
    labels: dict[int, bool] = {}
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            span, value = line.split()
            span, _, every = span.partition("/")
            first, _, last = span.partition("-")
            indices = range(int(first), int(last or first) + 1, int(every) if every else step)
        except ValueError:
            raise SystemExit(f"label line {n}: expected FIRST-LAST[/STEP] on|off|skip, got "
                             f"{line!r}") from None
        if value not in ("on", "off", "skip"):
            raise SystemExit(f"label line {n}: the label is on, off or skip, got {value!r}")
        for i in indices:
            if value == "skip":
                labels.pop(i, None)
            else:
                labels[i] = value == "off"
    return labels


def sheet(args: argparse.Namespace) -> None:
    frames = np.load(args.recording)["frames"]
    idx = list(range(args.start, min(len(frames), args.start + args.step * args.count),
                     args.step))
    tiles = []
    for i in idx:
        t = cv2.resize(frames[i], None, fx=args.scale, fy=args.scale,
                       interpolation=cv2.INTER_AREA).copy()
        cv2.putText(t, str(i), (3, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 0, 0), 1)
        tiles.append(t)
    while len(tiles) % args.cols:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i:i + args.cols]) for i in range(0, len(tiles), args.cols)]
    cv2.imwrite(args.out, np.vstack(rows)[:, :, ::-1])
    print(f"frames {idx[0]}-{idx[-1]} every {args.step} -> {args.out}")


def pack(args: argparse.Namespace) -> None:
    width = args.width
    frames, rows = [], []

    def add(path: str, labels: dict[int, bool]) -> None:
        data = np.load(path)
        images, track = data["frames"], str(data["track"])
        for i in sorted(labels):
            h = round(images.shape[1] * width / images.shape[2])
            frames.append(cv2.resize(images[i], (width, h), interpolation=cv2.INTER_AREA))
            rows.append({"track": track, "recording": Path(path).stem, "index": i,
                         "hud_speed": float(data["hud_speed"][i]), "off_road": labels[i]})

    for spec in args.labelled:
        path, labels_path, step = spec.split(":")
        add(path, parse_labels(Path(labels_path).read_text(), int(step)))
    for spec in args.robot or []:
        # a robot's drive along the racing line: every STEP-th frame, on the tarmac
        path, step = spec.split(":")
        n = len(np.load(path)["hud_speed"])
        add(path, dict.fromkeys(range(0, n, int(step)), False))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "frames.npz", frames=np.stack(frames))
    (out / "labels.json").write_text(json.dumps({"width": width, "frames": rows}, indent=0)
                                     + "\n")
    off = sum(r["off_road"] for r in rows)
    print(f"{len(rows)} frames ({off} off the tarmac) at {width} px -> {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    s = sub.add_parser("sheet", help="a contact sheet of a recording")
    s.add_argument("recording")
    s.add_argument("--start", type=int, default=0)
    s.add_argument("--step", type=int, default=6)
    s.add_argument("--count", type=int, default=36)
    s.add_argument("--cols", type=int, default=6)
    s.add_argument("--scale", type=float, default=0.5)
    s.add_argument("--out", required=True)
    p = sub.add_parser("pack", help="labelled frames into tests/data/torcs_offroad")
    p.add_argument("labelled", nargs="+", help="RECORDING.npz:LABELS.txt:STEP")
    p.add_argument("--robot", nargs="*", help="RECORDING.npz:STEP of a robot's drive (on)")
    p.add_argument("--width", type=int, default=64)
    p.add_argument("--out", default=str(OUT_DIR))
    args = ap.parse_args()
    sheet(args) if args.command == "sheet" else pack(args)


if __name__ == "__main__":
    main()
