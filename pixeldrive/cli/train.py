"""`pixeldrive train | eval | export | report`: learning from the sim and using what was learned."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ..agents.registry import DEFAULT_PRESET, PRESETS
from .common import (
    HelpFormatter,
    console,
    device_arg,
    seed_list_arg,
    set_arg,
    set_threads,
    threads_arg,
    workers_arg,
)


def _overrides(args: argparse.Namespace) -> dict:
    out: dict = {}
    if args.steps is not None:
        out["total_steps"] = args.steps
    if args.seed is not None:
        out["seed"] = args.seed
    if args.device is not None:
        out["device"] = args.device
    if args.source is not None:
        out["env.source"] = args.source
    if args.workers is not None:
        out["distributed.workers"] = args.workers
    for item in args.set or []:
        key, value = set_arg(item)
        out[key] = value
    return out


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train", help="train an agent (DQN/DDPG/TD3) from pixels; resumable",
        description="Train an agent on the built-in sim (or any gymnasium env with image "
        "observations). Each run gets a folder with its resolved config, per-episode metrics, "
        "checkpoints and a report. Ctrl-C or SIGTERM stops cleanly with a final checkpoint; "
        "--resume RUN continues where it stopped.",
        formatter_class=HelpFormatter)
    p.add_argument("--source", help="sim, or gym:ENV_ID (e.g. gym:CarRacing-v3); "
                   "default: the config's env.source (sim)")
    p.add_argument("--config", default=None,
                   help=f"a preset ({', '.join(PRESETS)}) or a YAML file; "
                   f"default: {DEFAULT_PRESET}")
    p.add_argument("--steps", type=int, help="env-step budget (default: the config's "
                   "total_steps, 300,000 in the from-scratch presets)")
    p.add_argument("--seed", type=int, help="seed of the run: weights, exploration, track "
                   "order (default: the config's seed, 0)")
    p.add_argument("--device", type=device_arg, help="torch device, e.g. cpu or cuda (default: the config's "
                   "device, cpu)")
    p.add_argument("--workers", type=workers_arg, metavar="N",
                   help="N env actors on Ray and one learner in this process (needs "
                   "pip install 'pixeldrive[distributed]'); 0: one process, acting and "
                   "learning in turn (default: the config's distributed.workers, 0)")
    p.add_argument("--address", help="the Ray cluster to run the actors on, e.g. "
                   "ray://HOST:10001 or auto (default: a local Ray with one CPU per actor)")
    p.add_argument("--run-dir", help="run folder (default: runs/<time>-<algorithm>)")
    p.add_argument("--resume", metavar="RUN", help="continue the run in this folder from its "
                   "latest checkpoint, with its own config (--steps, --device and --workers "
                   "may change)")
    p.add_argument("--set", action="append", metavar="FIELD=VALUE",
                   help="override any config field, e.g. --set replay_memory.memory_size=50000")
    p.set_defaults(func=run_train)

    e = sub.add_parser(
        "eval", help="evaluate a saved agent without exploration",
        description="Evaluate a checkpoint without exploration on held-out tracks.",
        formatter_class=HelpFormatter)
    e.add_argument("--checkpoint", required=True,
                   help="checkpoint folder, run folder (its latest), RUN/best (the checkpoint "
                   "of its best evaluation during training), or `pretrained`")
    e.add_argument("--episodes", type=int, default=None,
                   help="episodes (default: one per track seed)")
    e.add_argument("--track-seeds", type=seed_list_arg, default=None,
                   help="e.g. 1000-1019 (default: the config's eval_track_seeds)")
    e.add_argument("--device", type=device_arg, default="cpu", help="torch device, e.g. cpu or cuda")
    e.add_argument("--threads", type=threads_arg, default=None,
                   help="torch CPU threads (default: torch's; 1 beside other runs)")
    e.add_argument("--trust-source", action="store_true", help="trust a checkpoint whose env.source names a Python module (gym:MODULE:ID), "
                   "which building its env imports (see docs/security.md)")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.add_argument("--out", metavar="FILE", help="also write the JSON object (per-episode rows "
                   "included) to FILE, atomically")
    e.set_defaults(func=run_eval)

    x = sub.add_parser(
        "export", help="write a checkpoint's policy network alone, for play and eval",
        description="Copy the policy network of a checkpoint (the actor, or the Q network) "
        "into a checkpoint of its own under OUT, without critic, target networks or optimizer "
        "state: a third of the size, enough for `eval` and `play`, not for `--resume`. "
        "With --eval, the JSON of `pixeldrive eval --out` is copied beside it as eval.json. "
        "--format onnx or torchscript writes the policy as one graph for other runtimes "
        "instead (uint8 frames in, controls or Q values and their argmax out), with a model "
        "card (README.md) beside it.",
        formatter_class=HelpFormatter)
    x.add_argument("checkpoint", help="checkpoint folder or run folder")
    x.add_argument("--out", required=True, help="folder to write into (e.g. models/pretrained)")
    x.add_argument("--eval", metavar="FILE", help="an eval JSON to ship beside it (onnx, "
                   "torchscript: to quote in the model card)")
    x.add_argument("--format", choices=("safetensors", "onnx", "torchscript"),
                   default="safetensors", help="safetensors: a checkpoint pixeldrive loads; "
                   "onnx, torchscript: policy.onnx / policy.pt for other runtimes")
    x.add_argument("--name", help="the exported checkpoint's folder name (default: the "
                   "source checkpoint's, e.g. step-000300000)")
    x.set_defaults(func=run_export)

    r = sub.add_parser("report", help="redraw a run's report (report.json, report.png)",
                       description="Redraw report.json and report.png of a run folder.")
    r.add_argument("run", help="run folder")
    r.set_defaults(func=run_report)


def progress_printer(live: bool | None = None, every_s: float = 60.0,
                     clock=time.monotonic, label: str = "train"):
    """A `Trainer`'s progress callback and the bar it drives: a live bar on a terminal;
    elsewhere (a log file, a pipe) a plain line every `every_s` seconds and one per
    evaluation, since a bar there prints nothing until the run ends. Lines start `label`."""
    from rich.markup import escape
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    live = console.is_terminal if live is None else live
    bar = Progress(TextColumn(f"[bold]{escape(label)}[/bold]"), BarColumn(),
                   TextColumn("{task.completed:>9,} / {task.total:,} steps"),
                   TimeRemainingColumn(), TextColumn("{task.fields[status]}"), console=console,
                   transient=False, disable=not live)
    task = bar.add_task("train", total=1, status="")
    state: dict = {"ep": None, "printed": None, "printed_steps": 0, "eval_steps": None,
                   "updating": False}

    def log_line(row: dict, parts: list[str], now: float) -> None:
        steps, total = row["steps"], row["total_steps"]
        head = f"{label} {steps:,} / {total:,} steps ({steps / max(total, 1):.1%})"
        # the pace since the last line, once updates run: the warm-up before the first
        # update steps several times faster and would promise far too early an end
        was_updating, state["updating"] = state["updating"], bool(row.get("updates"))
        if was_updating and state["printed"] is not None and now > state["printed"]:
            rate = (steps - state["printed_steps"]) / (now - state["printed"])
            if rate > 0:
                head += f", {_duration(max(total - steps, 0) / rate)} left"
        console.print(" | ".join([head, *parts]))

    def show(row: dict) -> None:
        if row["kind"] == "pretrain":
            # before the run's bar: a line per tenth of the pretraining
            done, total = row["updates"], row["total"]
            if done == total or done % max(50, total // 10 // 50 * 50) == 0:
                console.print(f"pretraining on demonstrations: {done:,} / {total:,} updates, "
                              f"loss {row['loss']:.4f}, {row['seconds']:.0f} s")
            return
        if row["kind"] == "evaluating":  # on the bar only: a log gets the result's line
            if live:
                bar.update(task, completed=row["steps"], total=row["total_steps"],
                           status=f"evaluating: episode {row['done']} of {row['total']}")
            return
        if row["kind"] == "episode":
            state["ep"] = row
        ep = state["ep"]
        ev = row.get("last_eval")
        parts = []
        if row["kind"] == "tick":
            parts.append(f"{row['steps_per_s']:.0f} steps/s")
        if ep:
            parts.append(f"ep {ep['episode']} ret {ep['return']:.1f} mean100 {ep['mean100']:.1f}")
        parts.append(f"explore {row['exploration']:.3f}")
        if ev:
            parts.append(f"eval progress {ev['mean_progress']:.2f} laps "
                         f"{ev['lap_completion_rate']:.0%}")
        if live:
            bar.update(task, completed=row["steps"], total=row["total_steps"],
                       status=" | ".join(parts))
            return
        now = clock()
        new_eval = bool(ev) and ev.get("steps") != state["eval_steps"]
        if new_eval or state["printed"] is None or now - state["printed"] >= every_s:
            state["eval_steps"] = ev.get("steps") if ev else None
            log_line(row, parts, now)
            state["printed"], state["printed_steps"] = now, row["steps"]

    return bar, show


def _duration(seconds: float) -> str:
    """12 s, 7 min, 2.4 h."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _encoder_arithmetic(agent) -> str:
    """", pixel encoder in bf16" or in fp32, with why fp32 is slow: hours depend on it."""
    from pixeldrive.models.encoders import MnihEncoder, bf16_supported

    precisions = {m.precision for m in agent.policy_module().modules()
                  if isinstance(m, MnihEncoder)}
    if not precisions:
        return ""
    if precisions == {"fp32"} and agent.device.type == "cpu" and not bf16_supported("cpu"):
        return (", pixel encoder in fp32: this CPU has no native bf16, so updates take about "
                "twice as long as on one that has")
    return f", pixel encoder in {'/'.join(sorted(precisions))}"


def run_train(args: argparse.Namespace) -> int:
    from ..config import apply_overrides, load_config
    from ..train import Trainer, load_run_config

    if args.resume:
        run_dir = Path(args.resume)
        cfg = load_run_config(run_dir)
        given = [flag for flag, value in (("--config", args.config), ("--set", args.set),
                                          ("--seed", args.seed), ("--source", args.source),
                                          ("--run-dir", args.run_dir)) if value is not None]
        if given:  # each would be ignored: say so rather than resume something else
            raise ValueError(f"--resume continues a run with its own config; drop "
                             f"{', '.join(given)} (only --steps, --device and --workers may "
                             "change)")
        over = {k: v for k, v in _overrides(args).items()
                if k in ("total_steps", "device", "distributed.workers")}
        if over:
            cfg = apply_overrides(cfg.model_dump(mode="json"), str(run_dir / "config.yaml"), over)
    else:
        cfg = load_config(args.config or DEFAULT_PRESET, _overrides(args))
        run_dir = Path(args.run_dir or f"runs/{time.strftime('%Y%m%d-%H%M%S')}-{cfg.algorithm}")
    workers = cfg.distributed.workers
    if args.address and not workers:
        raise ValueError("--address names a Ray cluster for env actors: give --workers N too")
    bar, show = progress_printer()
    if workers:
        from ..distributed.learner import DistributedTrainer

        trainer = DistributedTrainer(cfg, run_dir, resume=bool(args.resume), progress=show,
                                     address=args.address)
    else:
        trainer = Trainer(cfg, run_dir, resume=bool(args.resume), progress=show)
    actors = f", {workers} env actor{'s' if workers > 1 else ''} on Ray" if workers else ""
    console.print(f"run folder: [bold]{run_dir}[/bold]  ({cfg.algorithm}, {cfg.env.source}, "
                  f"{cfg.total_steps:,} steps{actors}{_encoder_arithmetic(trainer.agent)})")
    with bar:
        result = trainer.train()
    if workers:
        wire = trainer.throughput()
        console.print(f"actors: {wire['bytes_per_transition'] or 0:,.0f} bytes per transition "
                      f"sent, {wire['publishes']} weight publishes, "
                      f"{wire['actor_restarts']} actor restarts")
    ev = result["last_eval"] or {}
    console.print(f"stopped ({result['stop_reason']}) after {result['steps']:,} steps, "
                  f"{result['episodes']} episodes, {result['updates']:,} updates, "
                  f"{result['wall_time'] / 60:.1f} min ({result['eval_time'] / 60:.1f} of them evaluating)")
    if result["converged"]:
        conv = result["converged"]
        console.print(f"converged: the mean of the last {cfg.target_window} returns reached "
                      f"{cfg.target_score:g} after {conv['episodes']} episodes, "
                      f"{conv['steps']:,} env steps")
    if ev:
        pace = (f", {ev['speed_vs_expert']:.2f}x the expert's speed"
                if ev.get("speed_vs_expert") is not None else "")
        console.print(f"last eval: progress {ev['mean_progress']:.2f} laps, lap completion "
                      f"{ev['lap_completion_rate']:.0%}{pace}, return {ev['mean_return']:.1f}")
    best = run_dir / "checkpoints" / "best"
    if best.is_file() and trainer.counters.best_eval:
        rank = trainer.counters.best_eval  # eval_rank: [laps, mean speed, return]
        speed = f", mean speed {rank[1]:.1f} m/s" if len(rank) == 3 and rank[1] > 0 else ""
        console.print(f"best eval: {best.read_text().strip()} (lap completion {rank[0]:.0%}"
                      f"{speed}, return {rank[-1]:.1f}): --checkpoint {run_dir / 'best'}")
    console.print(f"report: {run_dir / 'report.png'}  (resume: pixeldrive train --resume "
                  f"{run_dir})")
    return 0


def run_eval(args: argparse.Namespace) -> int:
    from ..envs.factory import make_env
    from ..evaluate import evaluate
    from ..saved import check_source_trusted, load_agent
    from ..sim.seeds import parse_seed_list

    if args.episodes is not None and args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes} (leave it out "
                         "for one episode per track seed)")
    set_threads(args.threads)
    cfg, agent, ckpt = load_agent(args.checkpoint, args.device)
    check_source_trusted(cfg, ckpt, args.trust_source)
    seeds = parse_seed_list(args.track_seeds or cfg.env.eval_track_seeds)
    episodes = args.episodes or len(seeds)
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps, evaluation=True, track_seeds=seeds)
    done: list[dict] = []

    def show(i: int, row: dict) -> None:
        done.append(row)
        lap = "lapped" if row["lap_completed"] else "off the road" if row["off_track"] else "no lap"
        pace = (f"  {row['speed_vs_expert']:.2f}x the expert's speed"
                if row.get("speed_vs_expert") is not None else "")
        track = f"track {row['track_seed']}  " if row["track_seed"] is not None else ""
        console.print(f"episode {i + 1}/{episodes}: {track}{lap}  progress "
                      f"{row['progress']:.2f}{pace}  return {row['return']:.1f}")

    try:
        result = evaluate(env, agent.greedy(), episodes,
                          seeds if cfg.env.source == "sim" else None,
                          difficulty=cfg.env.difficulty, action_repeat=cfg.env.action_repeat,
                          on_episode=show)
    except KeyboardInterrupt:
        if done:
            from ..evaluate import summarize

            part = summarize(done)
            console.print(f"stopped after {len(done)} of {episodes} episodes (nothing written): "
                          f"laps {part['lap_completion_rate']:.0%}, progress "
                          f"{part['mean_progress']:.3f}")
        raise
    result["checkpoint"] = str(ckpt)
    if args.out:
        from ..fileio import atomic_write_text

        atomic_write_text(Path(args.out), json.dumps(result, indent=1, allow_nan=False))
    if args.json:
        print(json.dumps(result, allow_nan=False))
    else:
        for k in ("episodes", "mean_return", "mean_progress", "lap_completion_rate",
                  "mean_speed", "off_track_rate", "speed_vs_expert"):
            value = result[k]
            shown = f"{value:.3f}" if isinstance(value, float) else "n/a" if value is None \
                else str(value)
            console.print(f"{k:>20}: {shown}")
        for name, part in result.get("by_direction", {}).items():
            console.print(f"{name:>20}: {part['episodes']} episodes, laps "
                          f"{part['lap_completion_rate']:.0%}, progress "
                          f"{part['mean_progress']:.3f}, speed vs expert "
                          f"{part['speed_vs_expert'] or 0:.2f}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    from ..config import dump_config
    from ..fileio import atomic_write_text
    from ..saved import export_policy

    if args.format != "safetensors":
        from ..export import export_model

        path = export_model(args.checkpoint, args.out, args.format, args.eval)
        console.print(f"policy written to {path} ({path.stat().st_size / 2**20:.1f} MiB), "
                      f"model card {path.parent / 'README.md'}")
        return 0
    cfg, ckpt = export_policy(args.checkpoint, args.out, args.name)
    out = Path(args.out)
    atomic_write_text(out / "config.yaml", dump_config(cfg))
    if args.eval:
        atomic_write_text(out / "eval.json", Path(args.eval).read_text())
    size = sum(f.stat().st_size for f in ckpt.iterdir())
    console.print(f"policy written to {ckpt} ({size / 2**20:.1f} MiB); try: pixeldrive eval "
                  f"--checkpoint {args.out}")
    return 0


def run_report(args: argparse.Namespace) -> int:
    from ..report import write_report

    summary = write_report(args.run)
    console.print(f"{summary['episodes']} episodes, {summary['steps']:,} steps; wrote "
                  f"{Path(args.run) / 'report.png'}")
    return 0
