"""`pixeldrive dataset import`, `export` and `relabel`: frames into a dataset, a dataset out
to another library's format, a dataset labelled again (the parsers are in data.py)."""

from __future__ import annotations

import argparse

from .common import console, ctrl_c_at_step_boundary, progress_bar


def run_import(args: argparse.Namespace) -> int:
    from ..data import import_folder

    bar = progress_bar("import")
    task = bar.add_task("import", total=None, status="")

    def row(k: int, n: int) -> None:
        check_ctrl_c()
        bar.update(task, completed=k, total=n)

    with bar, ctrl_c_at_step_boundary() as check_ctrl_c:
        s = import_folder(args.images_dir, args.csv, args.mapping, out=args.out,
                          preset=args.preset, force=args.force, raw=args.raw, size=args.size,
                          fps=args.fps, on_row=row)
    console.print(f"imported {s.steps + 1} frames ({s.steps} steps) as episode {s.index} of "
                  f"{args.out} → {s.path.name}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    bar = progress_bar("export")
    task = bar.add_task("export", total=None, status="")
    with bar:
        return {"minari": _export_minari, "lerobot": _export_lerobot}[args.format](
            args, lambda k, n: bar.update(task, completed=k, total=n))


def _export_minari(args: argparse.Namespace, on_episode) -> int:
    from ..data.minari_export import default_dataset_id, export_minari

    data = export_minari(args.dataset, args.out, args.dataset_id, on_episode=on_episode)
    dataset_id = args.dataset_id or default_dataset_id(args.dataset)
    where = f"MINARI_DATASETS_PATH={args.out} " if args.out else ""
    console.print(f"wrote Minari dataset {dataset_id} ({data.total_episodes} episodes, "
                  f"{data.total_steps} steps); read it with {where}python -c \"import minari; "
                  f"print(minari.load_dataset('{dataset_id}'))\"")
    return 0


def _export_lerobot(args: argparse.Namespace, on_episode) -> int:
    from ..data.lerobot_export import export_lerobot

    data = export_lerobot(args.dataset, args.out, args.dataset_id, fps=args.export_fps,
                          on_episode=on_episode)
    console.print(f"wrote LeRobot dataset {data.repo_id} ({data.meta.total_episodes} episodes, "
                  f"{data.meta.total_frames} frames at {data.fps} fps) in {data.root}; read it "
                  f"with LeRobotDataset('{data.repo_id}', root='{data.root}') (docs/ecosystem.md)")
    return 0


def run_relabel(args: argparse.Namespace) -> int:
    from ..data import Dataset
    from ..games import load_profile
    from ..relabel import RelabelError, relabel_dataset

    game = args.game or Dataset(args.dataset).manifest.get("game_profile")
    if not game:
        raise RelabelError(f"{args.dataset} names no game profile; give --game")
    profile = load_profile(game)
    if profile.line_teacher is None:
        raise RelabelError(f"game profile {profile.name!r} has no line_teacher section; add "
                           f"one (its fields are in docs/torcs.md), even empty: line_teacher: {{}}")
    s = relabel_dataset(args.dataset, args.reference, args.out, profile.line_teacher,
                        force=args.force, speed_bar=profile.speed_bar,
                        progress=console.print)
    tracks = ", ".join(f"{t} {n}" for t, n in s.tracks.items())
    console.print(f"relabelled {s.episodes} episodes ({s.steps} steps: {tracks}) into "
                  f"{args.out}; median match cost {s.median_cost:.4f}")
    if s.lost_episodes:
        console.print(f"{s.lost_episodes} episodes cut where the teacher lost the car: "
                      f"{s.lost_steps} steps left out (line_teacher.lost_cost)")
    return 0
