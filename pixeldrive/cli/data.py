"""`pixeldrive replay`, `pixeldrive dataset info|verify|import|export`."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from rich.markup import escape

from .common import HelpFormatter, console, human_size, progress_bar
from .dataset_io import run_export, run_import, run_relabel

DATASET_HELP = ("a dataset folder: manifest.json plus episodes/episode_NNNNNN.h5, one HDF5 file "
                "per episode (docs/datasets.md)")


def add_parser(sub: argparse._SubParsersAction) -> None:
    fmt = HelpFormatter
    p = sub.add_parser(
        "replay", help="play a dataset back and print per-episode stats",
        description="Play the episodes of a dataset back through DatasetReplayEnv (the same "
        "observations as Race-v0) and print steps, return, laps and mean speed of each. "
        "--video writes the colour frames where recorded (--raw), else the gray frames.",
        formatter_class=fmt)
    p.add_argument("dataset", help=DATASET_HELP)
    p.add_argument("--episodes", type=_positions, metavar="I[,I...]",
                   help="positions of the episodes to play (default: all)")
    p.add_argument("--video", metavar="PATH", help="write an mp4 of the episodes")
    p.add_argument("--json", action="store_true", help="print one JSON object per episode")
    p.set_defaults(func=run_replay)

    d = sub.add_parser("dataset", help="inspect, verify or import frame datasets",
                       description="Look into frame datasets, check them byte by byte, or "
                       "import a folder of images with a CSV of controls.")
    dsub = d.add_subparsers(dest="dataset_command", metavar="SUBCOMMAND")
    i = dsub.add_parser("info", help="episodes, steps, size on disk and read speed",
                        description="Print what a dataset holds: episodes, steps, size on disk, "
                        "stored bytes per gray frame against the raw 16 KiB, and frames/s of "
                        "sequential reading measured now.", formatter_class=fmt)
    i.add_argument("dataset", help=DATASET_HELP)
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=run_info)
    v = dsub.add_parser("verify", help="read every byte and check every episode",
                        description="Read every episode in full (HDF5 checksums catch corrupt "
                        "bytes) and check its structure. Names each bad file and episode; exits "
                        "1 if any is bad.", formatter_class=fmt)
    v.add_argument("dataset", help=DATASET_HELP)
    v.set_defaults(func=run_verify)
    m = dsub.add_parser(
        "import", help="import a folder of frames plus a CSV of controls",
        description="Import a drive recorded elsewhere: a folder of images and a CSV with one "
        "row per image (file name, timestamp, steering, pedals), as europilot writes. Row t's "
        "controls are the action on frame t. Columns are found by common names (img/image, "
        "timestamp/time, steer/steering/wheel-axis, accel/throttle/gas, brake) or named with "
        "--map FIELD=COLUMN[:LO:HI], where LO:HI is the raw range mapped onto the control's "
        "range (steer [-1, 1], pedals [0, 1]); e.g. --map steer=wheel-axis:-32768:32767,"
        "accel=gas:0:65535. --preset europilot sets europilot's columns and ranges.",
        formatter_class=fmt)
    m.add_argument("images_dir", metavar="IMAGES_DIR", help="folder of the image files")
    m.add_argument("csv", metavar="CSV", help="the CSV of controls")
    m.add_argument("--out", required=True, metavar="DIR", help="dataset folder (created, or "
                   "appended to: each import adds one episode)")
    m.add_argument("--map", dest="mapping", metavar="FIELD=COLUMN[:LO:HI],...",
                   help="fields: image, timestamp, steer, accel, brake")
    m.add_argument("--preset", choices=("europilot",), help="a known layout's columns")
    m.add_argument("--raw", action="store_true", help="also keep the colour images as they are")
    m.add_argument("--size", type=int, default=128, help="gray frame width and height")
    m.add_argument("--fps", type=float, default=10.0, help="frame rate assumed when neither a "
                   "timestamp column nor time-stamped file names exist")
    m.add_argument("--force", action="store_true", help="replace an existing dataset in --out")
    m.set_defaults(func=run_import)
    x = dsub.add_parser(
        "export", help="write a dataset in another library's format (Minari, LeRobot)",
        description="Write the dataset in another library's format, by that library's own "
        "writer. --format minari: the stacked observations the env returned (lossless), "
        "actions, rewards, terminations, truncations and the numeric info fields; "
        "`minari.load_dataset(ID)` then reads it (with MINARI_DATASETS_PATH set to --out); "
        "needs `pip install 'pixeldrive[minari]'`. --format lerobot: a LeRobotDataset (v3.0) "
        "folder, one row per step (the frame as a PNG image, the action, next.reward, "
        "next.done, next.terminated, next.truncated); `LeRobotDataset(ID, root=OUT)` then reads "
        "it; needs lerobot, installed as docs/ecosystem.md says (bash scripts/bootstrap.sh does).",
        formatter_class=fmt)
    x.add_argument("dataset", help=DATASET_HELP)
    x.add_argument("--format", choices=("minari", "lerobot"), default="minari",
                   help="the target format")
    x.add_argument("--out", metavar="DIR", help="minari: the Minari datasets root to write "
                   "under (default: Minari's, $MINARI_DATASETS_PATH or ~/.minari/datasets); "
                   "lerobot: the new dataset folder (default: $HF_LEROBOT_HOME/ID)")
    x.add_argument("--id", dest="dataset_id", metavar="ID", help="the Minari dataset id "
                   "(default: pixeldrive/<folder name>-v0) or LeRobot repo id (default: "
                   "pixeldrive/<folder name>)")
    x.add_argument("--fps", dest="export_fps", type=int, default=10, metavar="N",
                   help="lerobot: frames a second, for its timestamps (the sim and the game "
                   "loop run at 10)")
    x.set_defaults(func=run_export)
    r = dsub.add_parser(
        "relabel", help="label a screen dataset again with a reference driver's line",
        description="DAgger with a teacher that cannot be asked live (a game's own robot): "
        "each frame of DATASET (e.g. a clone's drives, `record --controller agent`) is "
        "registered against the --reference drives on the same track (`record --controller "
        "game`): the reference frame and the sideways offset and yaw that make it look like "
        "this one. Its new controls are the reference driver's steer there, corrected back to "
        "its line, and the pedals that hold a share of its speed there (the game profile's "
        "line_teacher section). The episodes are written to --out, frames as recorded; append "
        "them to the training dataset and clone again (docs/torcs.md).", formatter_class=fmt)
    r.add_argument("dataset", help="the screen dataset whose frames are relabelled")
    r.add_argument("--reference", required=True, metavar="DIR",
                   help="a dataset of the reference driver on the same tracks")
    r.add_argument("--out", required=True, metavar="DIR",
                   help="dataset folder for the relabelled episodes (created, or appended to)")
    r.add_argument("--game", metavar="PROFILE", help="the profile whose line_teacher settings "
                   "apply (default: the one the dataset was recorded with)")
    r.add_argument("--force", action="store_true", help="replace an existing dataset in --out")
    r.set_defaults(func=run_relabel)
    d.set_defaults(func=lambda args: d.print_help() or 2)


def _positions(value: str) -> list[int]:
    try:
        return [int(v) for v in value.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r}: give episode positions like 0,2,5") from None


def run_replay(args: argparse.Namespace) -> int:
    from ..envs.dataset import DatasetReplayEnv
    from ..episodes import run_episode
    from ..video import VideoWriter

    env = DatasetReplayEnv(args.dataset, episodes=args.episodes,
                           render_mode="rgb_array" if args.video else None)
    video: VideoWriter | None = None

    def open_video(obs: np.ndarray, info: dict) -> None:
        nonlocal video
        if args.video and video is None:
            frame = env.render()
            video = VideoWriter(args.video, env.metadata["render_fps"],
                                (frame.shape[1], frame.shape[0]))

    def write_frame(frame: np.ndarray) -> None:
        if video is not None:
            video.write(frame)

    try:
        for pos in env.episodes:
            st = run_episode(env, lambda obs: None, options={"episode": pos},
                             on_reset=open_video, on_frame=write_frame if args.video else None)
            _show_episode(args, env.episode.index, st.steps, st.total_reward, st.info, st.speeds)
    except BaseException:
        if video is not None:
            video.close(keep=False)
        raise
    finally:
        env.close()
    if video is not None:
        video.close()
        console.print(f"video written to {args.video}")
    return 0


def _show_episode(args, index: int, steps: int, total: float, info: dict, speeds: list) -> None:
    row = {"episode": index, "steps": steps, "return": None if math.isnan(total) else total,
           "laps": info.get("laps_done"), "mean_speed": float(np.mean(speeds)) if speeds else None,
           "termination": info.get("termination")}
    if args.json:
        print(json.dumps(row))
        return
    ret = "—" if row["return"] is None else f"{total:.1f}"
    laps = "—" if row["laps"] is None else f"{row['laps']:.3f}"
    speed = "—" if row["mean_speed"] is None else f"{row['mean_speed'] * 3.6:.0f} km/h"
    end = f"  end: {row['termination']}" if row["termination"] else ""
    console.print(f"episode {index}: {steps} steps  return {ret}  laps {laps}  "
                  f"mean speed {speed}{end}")


def run_info(args: argparse.Namespace) -> int:
    from ..data import RAW_FRAME_BYTES, Dataset

    ds = Dataset(args.dataset)
    heads = [ds.episode_info(i) for i in range(len(ds))]
    steps = sum(h.steps for h in heads)
    bpf = ds.bytes_per_frame()
    m = ds.manifest
    row = {
        "dataset": str(ds.root), "source": m.get("source"), "created": m.get("created"),
        "env": (m.get("env_spec") or {}).get("id"), "game_profile": m.get("game_profile"),
        "frame_shape": list(ds.frame_shape), "stack": ds.stack, "episodes": len(ds),
        "steps": steps, "frames": steps + len(ds), "raw_episodes": sum(h.has_raw for h in heads),
        "size_bytes": ds.size_bytes, "bytes_per_frame": bpf,
        "raw_bytes_per_frame": RAW_FRAME_BYTES, "read_frames_per_s": ds.read_speed(),
    }
    if args.json:
        print(json.dumps(row))
        return 0
    console.print(f"[bold]{escape(str(ds.root))}[/bold]  source {row['source']}  env {row['env'] or '—'}  "
                  f"created {row['created']}")
    console.print(f"episodes {len(ds)}  steps {steps:,}  frames {row['frames']:,} "
                  f"({ds.frame_shape[0]}×{ds.frame_shape[1]} gray, stack {ds.stack})  "
                  f"with colour frames: {row['raw_episodes']}")
    console.print(f"size on disk {human_size(row['size_bytes'])}  gray frame {bpf:,.0f} B stored vs "
                  f"{RAW_FRAME_BYTES:,} B raw ({RAW_FRAME_BYTES / max(bpf, 1):.1f}× smaller)")
    console.print(f"sequential read {row['read_frames_per_s']:,.0f} frames/s")
    return 0


def run_verify(args: argparse.Namespace) -> int:
    from ..data import Dataset

    ds = Dataset(args.dataset)
    bar = progress_bar("verify")
    task = bar.add_task("verify", total=max(1, len(ds)), status="")
    with bar:
        report = ds.verify(on_episode=lambda k, n: bar.update(task, completed=k))
    for w in report.warnings:
        console.print("[yellow]warning:[/yellow]", escape(w))
    for p in report.problems:
        console.print("[red]bad:[/red]", escape(p))
    if report.ok:
        console.print(f"OK: {report.episodes} episodes, {report.steps:,} steps, "
                      f"{report.frames:,} frames read and checked")
        return 0
    console.print(f"[red]{len(report.problems)} problem(s)[/red]; {report.clean} of "
                  f"{len(ds)} episodes read cleanly")
    return 1
