"""A pixel agent that drives, by imitation: expert demonstrations with noise, then DAgger.

1. Records `--episodes` expert laps on the training tracks through `--disturb` steering noise
   (`pixeldrive record --disturb`): the car strays, the dataset keeps the expert's answers,
   so it shows how to come back to the line.
2. Trains the `td3-imitation` preset on it: behaviour cloning of the actor and its encoder
   from the 4×128×128 frames, no env steps (`pixeldrive train`).
3. Evaluates the agent without exploration on the held-out tracks (`pixeldrive eval`).
4. DAgger, `--iterations` times: the agent drives `--dagger-episodes` episodes on the training
   tracks while the expert's corrections are stored (`pixeldrive record --controller agent
   --label expert`), appended to the dataset, and a new agent is cloned from all of it.

Every step is the CLI a user would run; the commands are printed and written into the JSON.
The demonstrated steps count as the budget of these entries (they take no env steps of
their own in training).

    python benchmarks/imitation.py --keep runs/imitation [--iterations 3] [--updates 4000]
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import tempfile
import time
from pathlib import Path

from host import host

from pixeldrive.cli import main as cli
from pixeldrive.data import Dataset
from pixeldrive.fileio import atomic_write_text


def run(argv: list[str]) -> None:
    print("$ pixeldrive " + shlex.join(argv), flush=True)
    rc = cli(argv)
    if rc != 0:
        raise SystemExit(f"pixeldrive {argv[0]} failed with exit status {rc}")


def evaluate(run_dir: Path, tracks: str, episodes: int) -> dict:
    out = run_dir / "eval.json"
    run(["eval", "--checkpoint", str(run_dir), "--track-seeds", tracks,
         "--episodes", str(episodes), "--out", str(out)])
    return json.loads(out.read_text())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="td3-imitation", help="preset or YAML to clone with")
    ap.add_argument("--episodes", type=int, default=40, help="expert episodes to record")
    ap.add_argument("--disturb", default="0.2", help="steer noise while recording the expert")
    ap.add_argument("--iterations", type=int, default=3, help="DAgger rounds after the first")
    ap.add_argument("--dagger-episodes", type=int, default=20,
                    help="episodes the agent drives per round, labelled by the expert")
    ap.add_argument("--updates", type=int, default=4000, help="cloning updates per agent")
    # both ways round (m: mirrored, right-hand corners), as the shipped agent was made
    ap.add_argument("--train-tracks", default="0-49,m0-49")
    ap.add_argument("--eval-tracks", default="1000-1019,m1000-1019")
    ap.add_argument("--eval-episodes", type=int, default=40)
    ap.add_argument("--difficulty", default="normal")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="more config overrides for every training run")
    ap.add_argument("--keep", help="work folder (dataset, runs); default: a temporary one")
    ap.add_argument("--out", default="benchmarks/results/imitation.json")
    args = ap.parse_args(argv)
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="pd-imitation-"))
    root.mkdir(parents=True, exist_ok=True)
    data = root / "expert"
    result: dict = {"benchmark": "imitation", "command": shlex.join(sys.argv),
                    "machine": host(),
                    "settings": vars(args), "rounds": []}
    started = time.perf_counter()
    if not data.exists():
        run(["record", "--controller", "expert", "--episodes", str(args.episodes),
             "--track-seed", args.train_tracks, "--difficulty", args.difficulty,
             "--disturb", args.disturb, "--out", str(data)])
    sets = [f"demonstrations.dataset={data}", f"demonstrations.pretrain_updates={args.updates}",
            f"env.track_seeds={args.train_tracks}", f"env.eval_track_seeds={args.eval_tracks}",
            f"env.difficulty={args.difficulty}", "evaluation_samples=0", *args.set]
    for k in range(args.iterations + 1):
        run_dir = root / f"round{k}"
        ds = Dataset(data)
        steps = sum(ds.episode_info(i).steps for i in range(len(ds)))
        t = time.perf_counter()
        if not (run_dir / "report.json").exists():
            argv = ["train", "--config", args.config, "--run-dir", str(run_dir)]
            for s in sets:
                argv += ["--set", s]
            run(argv)
        train_s = time.perf_counter() - t
        ev = evaluate(run_dir, args.eval_tracks, args.eval_episodes)
        row = {"round": k, "demo_steps": steps, "train_s": train_s,
               "demonstrations": json.loads((run_dir / "demonstrations.json").read_text()),
               **{key: ev[key] for key in ("episodes", "mean_progress", "lap_completion_rate",
                                            "speed_vs_expert", "off_track_rate", "mean_return",
                                            "mean_speed")}}
        result["rounds"].append(row)
        result["wall_s"] = time.perf_counter() - started
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out, json.dumps(result, indent=1))
        print(f"round {k}: {steps} demonstrated steps → held-out progress "
              f"{row['mean_progress']:.3f} laps, laps completed {row['lap_completion_rate']:.0%},"
              f" speed vs expert {row['speed_vs_expert']:.2f}", flush=True)
        if k < args.iterations:
            run(["record", "--controller", "agent", "--checkpoint", str(run_dir),
                 "--label", "expert", "--episodes", str(args.dagger_episodes),
                 "--track-seed", args.train_tracks, "--difficulty", args.difficulty,
                 "--seed", str(1000 * (k + 1)), "--out", str(data)])
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
