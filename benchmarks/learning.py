"""Learning curves on pixeldrive/Race-v0: our agents and stable-baselines3's, same budget.

Each entry trains for `--steps` env steps on the training tracks and is evaluated without
exploration every `--eval-interval` env steps and at the end on held-out tracks (episode i
drives eval track i mod n from the grid) by `pixeldrive.evaluate.evaluate`, the same episodes
for every entry: env steps, wall-clock seconds of training so far (evaluations left out,
summed over resumed sessions), updates, lap completion rate, mean progress (laps), mean
speed, off-road rate, mean return and speed against the expert's lap.

Our entries run through `pixeldrive.train.Trainer`. The peers are SB3's `DQN("CnnPolicy")`
over the same 1053 discrete controls and `TD3("CnnPolicy")` over the continuous ones (SB3's
NatureCNN), with the rl-zoo Atari DQN settings scaled to the budget: replay of min(100k,
steps) transitions (`optimize_memory_usage`: about 6.5 GB at 100k), learning from 1 % of the
budget on, batch 32, one gradient step per 4 env steps, target copy every 1000 env steps,
epsilon 1 -> 0.01 over the first 10 %, Adam 1e-4, grad norm 10. TD3 keeps SB3's defaults
(Adam 1e-3, tau 0.005, policy delay 2, target noise 0.2 clipped at 0.5) with rl-zoo's
Gaussian action noise of 0.1, and the same replay, batch and train_freq;
`--sb3-set sb3-td3:action_noise_sigma=[0.6,0.6,0.1]` gives it the td3 preset's noise (SB3's
scale is [-1, 1] for every control).

`--set strategy.random_brake=P` also reaches SB3's DQN: its env's `action_space.sample()`,
which SB3 explores with, then brakes at the same rate as our epsilon-greedy's random actions.

The periodic evaluations drive the validation tracks (`pixeldrive.track_sets`), which also
choose each run's `checkpoints/best`; the test tracks are driven only by the honest mode
below. (Before, they drove 1000-1019, which both chose `best` and were reported, and so
gave optimistic figures.) With `--pick-tracks 2000-2019` every evaluation is repeated on those tracks,
`checkpoints/best` is ranked there (lap completion, then speed if it laps, then return), and
each run's summary gives the held-out figures of the evaluation chosen (`picked_*`).

In pieces: rerunning with the same `--keep DIR` resumes unfinished runs (ours from the
Trainer's latest checkpoint, SB3's from the model saved at its last evaluation) and skips
finished ones. Replay memories are not saved: a resumed run refills `start_training_at` (SB3:
`learning_starts`) transitions before it updates again. The JSON is rewritten after every
evaluation, so Ctrl-C keeps what was measured.

    python benchmarks/learning.py --entries dqn,sb3-dqn --seeds 0,1,2 --steps 300000 \\
        --eval-interval 25000 --keep runs/learning --device cuda

The honest mode (`learning_test.py`): `--preset NAME --seeds 0-4` trains the seeds one after
another in `--keep` (default runs/sweep; rerun to resume: finished seeds are skipped), then
drives each seed's best checkpoint over the test set and reports the IQM and 95 % bootstrap
interval over seeds of lap completion and speed vs the expert, the worst seed, and a page
of the failures; `--runs DIR...` does only the test, for run folders already trained:

    python benchmarks/learning.py --preset td3 --seeds 0-4 --steps 100000 --threads 1
    python benchmarks/learning.py --runs runs/sweep/td3 --label td3
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import torch

from pixeldrive.checkpoint import CheckpointError, read_meta, resolve_checkpoint
from pixeldrive.cli.train import progress_printer
from pixeldrive.fileio import atomic_write_text, read_jsonl, truncate_jsonl
from pixeldrive.sim.seeds import parse_seed_list
from pixeldrive.track_sets import TRAINING, VALIDATION, check_not_test
from pixeldrive.train import Trainer, load_run_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from host import host  # noqa: E402
from learning_common import curve_row, parse_sets, train_config  # noqa: E402
from learning_report import plot, show, summary, table  # noqa: E402
from learning_sb3 import SB3_ENTRIES, run_sb3, sb3_action_noise, sb3_kwargs  # noqa: E402, F401
from learning_test import evaluate_seeds, find_runs  # noqa: E402

BN = {"network.batch_norm": True, "critic.batch_norm": True}
OU = {"strategy.method": "ornstein_uhlenbeck", "strategy.theta": [0.6, 1.0, 1.0],
      "strategy.mu": [0.0, 0.5, -0.1], "strategy.sigma": [0.3, 0.1, 0.05]}  # the seeds' OU noise
# the seeds' start: the policy plus noise from the first step, the sim's own penalties
SEEDS_START = {"strategy.random_start": False, "strategy.random_brake": None,
               "saturation_penalty": 0.0, "env.offroad_penalty": 20.0, "env.stuck_penalty": 20.0}
ENTRIES: dict[str, tuple[str, dict[str, Any], str]] = {  # name: (preset, overrides, what)
    "dqn": ("dqn", {}, "DQN over 1053 discrete controls, pixels"),
    "ddqn": ("ddqn", {}, "double DQN, pixels"),
    "d3qn": ("d3qn", {}, "dueling double DQN, pixels"),
    "ddpg": ("ddpg", {}, "DDPG, pixels, Gaussian noise"),
    "td3": ("td3", {}, "TD3, pixels, Gaussian noise"),
    "ddpg-state": ("ddpg-state", {}, "DDPG on the low-dim TORCS-like state (the baseline)"),
    "ddpg-bn": ("ddpg", BN, "DDPG with batch norm in actor and critic"),
    "td3-bn": ("td3", BN, "TD3 with batch norm in actor and critic"),
    "ddpg-state-bn": ("ddpg-state", BN, "state DDPG with batch norm"),
    "ddpg-state-seeds": ("ddpg-state", {**OU, **SEEDS_START},
                         "state DDPG as the seeds ran it: OU noise, no random start"),
    "dqn-combined": ("dqn", {"replay_memory.mode": "combined"}, "DQN, combined replay"),
    "ddpg-combined": ("ddpg", {"replay_memory.mode": "combined"}, "DDPG, combined replay"),
    "td3-combined": ("td3", {"replay_memory.mode": "combined"}, "TD3, combined replay"),
    "ddpg-ou": ("ddpg", OU, "DDPG with the seeds' OU noise"),
    "td3-ou": ("td3", OU, "TD3 with DDPG's OU noise"),
    # learning from demonstrations (--demos): pretrained on them, the replay seeded with them;
    # the demonstrated steps are reported beside the env steps
    "td3-demos": ("td3", {"demonstrations": "DEMOS"}, "TD3, pixels, from --demos first"),
    "d3qn-demos": ("d3qn", {"demonstrations": "DEMOS"}, "dueling double DQN, from --demos first"),
}
HEADLINE = "dqn,d3qn,ddpg,td3,ddpg-state,sb3-dqn,sb3-td3"


class ReportingTrainer(Trainer):
    """The project's Trainer, handing each evaluation's curve row to `on_eval`. With pick
    tracks, every evaluation on the held-out tracks is followed by one on the pick tracks
    (logged to picks.jsonl), and that one is what the Trainer ranks for `checkpoints/best`."""

    def __init__(self, cfg, run_dir: Path, resume: bool, on_eval,
                 pick_seeds: list[int] | None = None, progress=None) -> None:
        super().__init__(cfg, run_dir, resume=resume, progress=progress)
        self.on_eval, self.pick_seeds, self._log_as = on_eval, pick_seeds, None
        if resume:  # as the Trainer does with evals.jsonl
            steps = self.counters.steps
            truncate_jsonl(run_dir / "picks.jsonl", lambda r: r["steps"] <= steps)

    def _log(self, name: str, row: dict[str, Any]) -> None:
        super()._log(self._log_as or name, row)

    def run_eval(self) -> dict[str, Any]:
        out = super().run_eval()
        pick = None
        if self.pick_seeds:
            held_out, self.eval_seeds, self._log_as = self.eval_seeds, self.pick_seeds, \
                "picks.jsonl"
            try:
                pick = super().run_eval()  # last: it is the one `_note_best` ranks
            finally:
                self.eval_seeds, self._log_as = held_out, None
        self.on_eval(curve_row(out, pick))
        return self.last_eval


def our_curve(run_dir: Path) -> list[dict[str, Any]]:
    picks = {r["steps"]: r for r in read_jsonl(run_dir / "picks.jsonl")}
    return [curve_row(e, picks.get(e["steps"])) for e in read_jsonl(run_dir / "evals.jsonl")]


def run_ours(name: str, seed: int, args, run_dir: Path, record) -> list[dict]:
    preset, overrides, _ = ENTRIES[name]
    cfg = train_config(preset, args, seed, {**overrides, **parse_sets(args.set, name)})
    steps = None
    if (run_dir / "config.yaml").exists():
        try:
            steps = read_meta(resolve_checkpoint(run_dir))["counters"]["steps"]
        except CheckpointError:  # killed before its first checkpoint: start it again
            shutil.rmtree(run_dir)
    if steps is not None:
        # through today's defaults, so a field added since the run started does not count
        saved = load_run_config(run_dir).model_dump(mode="json")
        if any(saved.get(k) != v for k, v in cfg.model_dump(mode="json").items()
               if k not in ("total_steps", "device", "num_threads")):
            raise SystemExit(f"{run_dir} holds a run of another config; use another --keep")
        evals = read_jsonl(run_dir / "evals.jsonl")
        if steps >= cfg.total_steps and evals and evals[-1]["steps"] == steps:
            print(f"{name} seed {seed}: finished at {steps} env steps, skipped")
            return our_curve(run_dir)
    pick_seeds = parse_seed_list(args.pick_tracks) if args.pick_tracks else None
    # a line every --log-every seconds between the evaluations' lines (a bar on a terminal)
    bar, progress = progress_printer(every_s=args.log_every, label=f"{name} seed {seed}")
    trainer = ReportingTrainer(cfg, run_dir, steps is not None, record, pick_seeds, progress)
    for row in our_curve(run_dir):  # what a resumed run measured before
        record(row, quiet=True)
    with bar:
        stop_reason = trainer.train()["stop_reason"]
    if stop_reason in ("SIGINT", "SIGTERM"):
        raise KeyboardInterrupt
    return our_curve(run_dir)


def parser() -> argparse.ArgumentParser:
    listing = "\n".join(f"  {n:14} {d}" for n, (*_, d) in {**ENTRIES, **SB3_ENTRIES}.items())
    class Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
        pass

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=Formatter,
                                 epilog=f"entries (--entries):\n{listing}")
    ap.add_argument("--entries", default=HEADLINE, help="comma list of entries (below)")
    ap.add_argument("--seeds", default="0", help="e.g. 0,1,2 or 0-4; every entry runs once per "
                    "seed (seed-major order)")
    ap.add_argument("--steps", type=int, default=300_000, help="env-step budget per run")
    ap.add_argument("--eval-interval", type=int, default=25_000,
                    help="env steps between evaluations (0: only at the end)")
    ap.add_argument("--eval-episodes", type=int, default=len(VALIDATION.tracks()),
                    help="episodes per evaluation; episode i drives eval track i mod n")
    ap.add_argument("--train-tracks", default=TRAINING.seeds, help="track seeds to train on")
    ap.add_argument("--eval-tracks", default=VALIDATION.seeds,
                    help="the tracks of the evaluations during training, which choose `best` "
                    "(never the test set's)")
    ap.add_argument("--pick-tracks", default="", metavar="SEEDS",
                    help="also evaluate on these tracks (e.g. 2000-2019) after each held-out "
                    "evaluation, and choose each run's best checkpoint on them, so the "
                    "held-out figures of the one chosen are not chosen on the held-out tracks")
    ap.add_argument("--difficulty", default="normal", choices=("easy", "normal", "hard"),
                    help="the track generator's settings, for training and held-out tracks")
    ap.add_argument("--device", default="cpu", help="cpu or cuda, for every entry")
    ap.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's)")
    ap.add_argument("--log-every", type=float, default=300.0, metavar="SECONDS",
                    help="off a terminal, a progress line (steps, time left, last episode) "
                         "this often between evaluations, on stderr; our entries only")
    ap.add_argument("--demos", metavar="DATASET", help="demonstrations for the *-demos entries "
                    "(e.g. pixeldrive record --disturb 0.2 --episodes 40 --track-seed 0-49)")
    ap.add_argument("--demo-updates", type=int, default=2000,
                    help="pretraining updates on --demos (cloning + TD) before the first step")
    ap.add_argument("--demo-bc", type=float, default=0.0, metavar="W",
                    help="td3-demos: keep cloning during RL with this weight (TD3+BC)")
    ap.add_argument("--set", action="append", default=[], metavar="[ENTRY:]KEY=VALUE",
                    help="config override for our entries (and the env of the SB3 ones), "
                    "e.g. network.width=0.5 or td3:strategy.sigma=[0.1,0.1,0.05]; repeatable")
    ap.add_argument("--sb3-set", action="append", default=[], metavar="[ENTRY:]KEY=VALUE",
                    help="SB3 constructor argument, e.g. buffer_size=50000 or "
                    "sb3-dqn:exploration_fraction=0.3 (dotted keys reach into policy_kwargs)")
    ap.add_argument("--keep", metavar="DIR",
                    help="keep run folders here; rerunning with it resumes and skips")
    ap.add_argument("--out", default="benchmarks/results/learning.json",
                    help="the JSON: curves and summaries per entry and seed, machine, command")
    ap.add_argument("--plot", default="benchmarks/results/learning.png",
                    help="mean progress against env steps and against training hours")
    honest = ap.add_argument_group("honest mode (learning_test.py): seeds on the test set")
    honest.add_argument("--preset", choices=sorted(ENTRIES), metavar="ENTRY",
                        help="train --seeds of this entry (a preset, e.g. td3) one after "
                        "another in --keep (default runs/sweep), then test them")
    honest.add_argument("--runs", nargs="+", metavar="RUN",
                        help="test these instead: run folders, a folder of them (a sweep's), "
                        "checkpoints or shipped agents (pretrained/td3-scratch)")
    honest.add_argument("--label", help="the name of the results (default: the preset, or "
                        "the first run's folder name)")
    honest.add_argument("--pick", choices=("best", "latest"), default="best",
                        help="which checkpoint of each run folder is tested")
    honest.add_argument("--test-per-group", type=int, default=None, metavar="N",
                        help="only the first N tracks of each test group (a quick look; the "
                        "default, every track, is what to report)")
    honest.add_argument("--test-out", default="benchmarks/results",
                        help="where learning-test-LABEL.json and its folder go")
    return ap


def parse_seeds(text: str) -> list[int]:
    try:
        seeds = parse_seed_list(text)
    except ValueError as exc:
        raise SystemExit(f"--seeds: {exc}") from None
    if not all(isinstance(s, int) for s in seeds):
        raise SystemExit(f"--seeds {text!r}: training seeds are numbers, e.g. 0,1,2 or 0-4")
    return seeds


def honest(args: argparse.Namespace, argv: list[str]) -> int:
    """`--preset`: train the seeds (resuming), then test; `--runs`: test only."""
    if args.test_per_group is not None and args.test_per_group < 1:
        raise SystemExit("--test-per-group must be at least 1 (leave it out for every track)")
    if args.threads:
        torch.set_num_threads(args.threads)
    command = " ".join(["python", "benchmarks/learning.py", *argv])
    if args.runs:
        runs = find_runs(args.runs, args.pick)
        label = args.label or Path(args.runs[0].rstrip("/")).name
    else:
        root = Path(args.keep or "runs/sweep") / args.preset
        runs = {}
        for seed in parse_seeds(args.seeds):
            run_dir = root / f"seed{seed}"
            run_ours(args.preset, seed, args, run_dir,
                     lambda row, quiet=False, seed=seed: quiet or show(args.preset, seed, row))
            runs[f"seed{seed}"] = str(run_dir / args.pick)
        label = args.label or args.preset
    evaluate_seeds(label, runs, args, command, host(args.device))
    return 0


def describe(name: str, args: argparse.Namespace) -> dict[str, Any]:
    if name in SB3_ENTRIES:
        algo, _, what = SB3_ENTRIES[name]
        return {"kind": "sb3", "description": what, "algorithm": algo,
                "sb3_kwargs": sb3_kwargs(name, args), "seeds": {}}
    preset, overrides, what = ENTRIES[name]
    return {"kind": "pixeldrive", "description": what, "preset": preset,
            "overrides": {**overrides, **parse_sets(args.set, name)}, "seeds": {}}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    if args.preset or args.runs:
        return honest(args, argv)
    names = [n.strip() for n in args.entries.split(",") if n.strip()]
    unknown = [n for n in names if n not in ENTRIES and n not in SB3_ENTRIES]
    if unknown or args.eval_episodes < 1:
        raise SystemExit(f"unknown entries {unknown}; see --help" if unknown
                         else "--eval-episodes must be at least 1")
    seeds = parse_seeds(args.seeds)
    if args.pick_tracks:
        try:
            shared = set(parse_seed_list(args.pick_tracks)) & set(parse_seed_list(args.eval_tracks))
        except ValueError as exc:
            raise SystemExit(f"--pick-tracks / --eval-tracks: {exc}") from None
        if shared:
            raise SystemExit(f"--pick-tracks shares {sorted(shared)[:5]} with --eval-tracks: "
                             "a checkpoint chosen on held-out tracks is not held out")
        try:
            check_not_test(parse_seed_list(args.pick_tracks), "chosen on")
        except ValueError as exc:
            raise SystemExit(f"--pick-tracks: {exc}") from None
    if args.threads:
        torch.set_num_threads(args.threads)
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="pd-learning-"))
    out, png = Path(args.out), Path(args.plot)
    settings = ("steps", "eval_interval", "eval_episodes", "train_tracks", "eval_tracks",
                "pick_tracks", "difficulty", "device", "threads", "set", "sb3_set")
    results: dict[str, Any] = {
        "benchmark": "learning", "command": " ".join(["python", "benchmarks/learning.py", *argv]),
        "machine": host(args.device), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
        "settings": {**{k: getattr(args, k) for k in settings}, "seeds": seeds},
        "entries": {n: describe(n, args) for n in names}}
    runs = results["entries"]

    def write() -> None:
        for entry in runs.values():
            for run in entry["seeds"].values():
                run["summary"] = summary(run["curve"])
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out, json.dumps(results, indent=1) + "\n")

    status = 0
    try:
        for seed in seeds:
            for name in names:
                run_dir = root / name / f"seed{seed}"
                run = runs[name]["seeds"][str(seed)] = {
                    "run_dir": str(run_dir), "status": "running", "curve": []}

                def record(row: dict, quiet: bool = False, run=run, name=name, seed=seed):
                    run["curve"].append(row)
                    write()
                    if not quiet:
                        show(name, seed, row)

                go = run_sb3 if name in SB3_ENTRIES else run_ours
                run["curve"], run["status"] = go(name, seed, args, run_dir, record), "finished"
                write()
    except Exception as exc:  # Ctrl-C inside torch.save comes back as a RuntimeError
        if not isinstance(exc.__context__, KeyboardInterrupt):
            raise
        status = 130
    except KeyboardInterrupt:
        status = 130
    if status:
        for run in (r for e in runs.values() for r in e["seeds"].values()):
            run["status"] = "interrupted" if run["status"] == "running" else run["status"]
        print(f"\ninterrupted: continue with --keep {root}")
    write()
    plot(results, png)
    table(results)
    print(f"wrote {out} and {png}")
    if not args.keep and status == 0:
        shutil.rmtree(root, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
