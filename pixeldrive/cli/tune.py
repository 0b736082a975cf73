"""`pixeldrive tune`: a hyperparameter search over a preset (pixeldrive.tune, on Optuna)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from .common import HelpFormatter, console


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tune", help="search a preset's hyperparameters (Optuna; pip install 'pixeldrive[tune]')",
        formatter_class=HelpFormatter,
        description="Run the trials of a search-space YAML (e.g. configs/seeds/lunar-ddpg"
        ".tune.yaml): each one a training run, scored by episodes or env steps to the "
        "preset's goal. The study lives in DIR/study.db: run the same command again to "
        "resume it (also after a kill), or in several shells at once to share it; the best "
        "config is written to DIR/best.yaml.")
    p.add_argument("space", help="search-space YAML")
    p.add_argument("--run-dir", help="the study's folder (default: runs/tune-<space name>)")
    p.add_argument("--plot", action="store_true", help="also draw DIR/study.png (matplotlib)")
    p.add_argument("--json", action="store_true", help="print the best trial as JSON")
    p.set_defaults(func=run_tune)


def run_tune(args: argparse.Namespace) -> int:
    from ..tune import plot_study, run_study

    name = Path(args.space).name.removesuffix(".yaml").removesuffix(".tune")
    tune_dir = Path(args.run_dir or f"runs/tune-{name}")
    started = time.perf_counter()

    def show(row: dict) -> None:
        value = "—" if row["value"] is None else f"{row['value']:g}"
        console.print(f"trial {row['number']}: {row['state'].lower()} {value}  "
                      f"({row['finished']}/{row['trials']} finished)")

    summary = run_study(args.space, tune_dir, on_trial=None if args.json else show)
    if args.plot:
        plot_study(tune_dir, args.space)
    if args.json:
        print(json.dumps(summary))
    elif summary["best"] is None:
        console.print(f"no trial completed ({summary['finished']} pruned) in "
                      f"{time.perf_counter() - started:.0f} s; {tune_dir}/study.db keeps them")
    else:
        best = summary["best"]
        console.print(f"best: trial {best['number']}, {summary['objective']} {best['value']:g}, "
                      f"{best['params']}; config in {tune_dir / 'best.yaml'}")
    return 0
