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

In pieces: rerunning with the same `--keep DIR` resumes unfinished runs (ours from the
Trainer's latest checkpoint, SB3's from the model saved at its last evaluation) and skips
finished ones. Replay memories are not saved: a resumed run refills `start_training_at` (SB3:
`learning_starts`) transitions before it updates again. The JSON is rewritten after every
evaluation, so Ctrl-C keeps what was measured.

    python benchmarks/learning.py --entries dqn,sb3-dqn --seeds 0,1,2 --steps 300000 \\
        --eval-interval 25000 --keep runs/learning --device cuda
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from pixeldrive.checkpoint import CheckpointError, atomic_write_text, read_meta, resolve_checkpoint
from pixeldrive.config import load_config, parse_seed_list, set_dotted
from pixeldrive.envs.factory import make_env
from pixeldrive.envs.wrappers import RandomBrakeSampling
from pixeldrive.evaluate import evaluate
from pixeldrive.report import read_jsonl
from pixeldrive.train import Trainer, load_run_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from learning_report import machine, plot, show, summary, table  # noqa: E402

EVAL_SEED = 10_000  # the Trainer's evaluation seed: every entry drives the same episodes
METRICS = ("lap_completion_rate", "mean_progress", "mean_speed", "off_track_rate",
           "mean_return", "speed_vs_expert")
CURVE = ("steps", "train_wall_s", "updates", *METRICS, "eval_wall_s")
BN = {"network.batch_norm": True, "critic.batch_norm": True}
OU = {"strategy.method": "ornstein_uhlenbeck", "strategy.theta": [0.6, 1.0, 1.0],
      "strategy.mu": [0.0, 0.5, -0.1], "strategy.sigma": [0.3, 0.1, 0.05]}  # configs/ddpg-state.yaml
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
SB3_ENTRIES = {"sb3-dqn": ("DQN", "dqn", "stable-baselines3 DQN('CnnPolicy'), 1053 controls"),
               "sb3-td3": ("TD3", "td3", "stable-baselines3 TD3('CnnPolicy')")}
HEADLINE = "dqn,d3qn,ddpg,td3,ddpg-state,sb3-dqn,sb3-td3"


def parse_sets(items: list[str], entry: str) -> dict[str, Any]:
    """`KEY=VALUE` for every entry, `ENTRY:KEY=VALUE` for one; values are YAML."""
    if bad := [i for i in items if "=" not in i]:
        raise SystemExit(f"expected [ENTRY:]KEY=VALUE, got {bad[0]!r}")
    split = [(*k.strip().rpartition(":")[::2], v) for k, v in (i.split("=", 1) for i in items)]
    return {key: yaml.safe_load(raw) for scope, key, raw in split if scope in ("", entry)}


def train_config(preset: str, args: argparse.Namespace, seed: int, extra: dict[str, Any]):
    if extra.get("demonstrations") == "DEMOS":
        if not args.demos:
            raise SystemExit("the *-demos entries need --demos DATASET (pixeldrive record)")
        extra = {**extra, "demonstrations": {"dataset": str(Path(args.demos).resolve()),
                                             "pretrain_updates": args.demo_updates,
                                             "batch_size": 64, "bc_weight": args.demo_bc}}
    return load_config(preset, {
        "total_steps": args.steps, "seed": seed, "eval_interval": args.eval_interval,
        "evaluation_samples": args.eval_episodes, "env.track_seeds": args.train_tracks,
        "env.eval_track_seeds": args.eval_tracks, "env.difficulty": args.difficulty,
        "device": args.device, "num_threads": args.threads or None, **extra})


def curve_row(row: dict[str, Any]) -> dict[str, Any]:
    """A row of evals.jsonl as a curve point; the Trainer's clock names are translated."""
    row = {"train_wall_s": row.get("train_time"), "eval_wall_s": row.get("eval_seconds"), **row}
    return {k: row.get(k) for k in CURVE}


def read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}


class ReportingTrainer(Trainer):
    """The project's Trainer, handing each evaluation's curve row to `on_eval`."""

    def __init__(self, cfg, run_dir: Path, resume: bool, on_eval) -> None:
        super().__init__(cfg, run_dir, resume=resume)
        self.on_eval = on_eval

    def run_eval(self) -> dict[str, Any]:
        out = super().run_eval()
        self.on_eval(curve_row(out))
        return out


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
            return [curve_row(e) for e in evals]
    trainer = ReportingTrainer(cfg, run_dir, steps is not None, record)
    for row in read_jsonl(run_dir / "evals.jsonl"):  # what a resumed run measured before
        record(curve_row(row), quiet=True)
    if trainer.train()["stop_reason"] in ("SIGINT", "SIGTERM"):
        raise KeyboardInterrupt
    return [curve_row(e) for e in read_jsonl(run_dir / "evals.jsonl")]


def sb3_kwargs(name: str, args: argparse.Namespace) -> dict[str, Any]:
    kw: dict[str, Any] = {"buffer_size": min(100_000, args.steps),
                          "learning_starts": max(args.steps // 100, 100), "batch_size": 32,
                          "gamma": 0.99, "train_freq": 4, "gradient_steps": 1,
                          "optimize_memory_usage": True,
                          "replay_buffer_kwargs": {"handle_timeout_termination": False},
                          "policy_kwargs": {"normalize_images": True}}
    if name == "sb3-dqn":
        kw.update(learning_rate=1e-4, target_update_interval=1000, exploration_fraction=0.1,
                  exploration_initial_eps=1.0, exploration_final_eps=0.01, max_grad_norm=10.0)
    else:
        kw.update(learning_rate=1e-3, tau=0.005, policy_delay=2, target_policy_noise=0.2,
                  target_noise_clip=0.5, action_noise_sigma=0.1)
    for key, value in parse_sets(args.sb3_set, name).items():
        set_dotted(kw, key, value)
    return kw


def sb3_action_noise(sigma: float | list[float]):
    """SB3's Gaussian action noise: one sigma, or three (steer, accel, brake), in SB3's
    [-1, 1] action scale (twice ours for accel and brake)."""
    from stable_baselines3.common.noise import NormalActionNoise

    values = np.atleast_1d(np.asarray(sigma, dtype=float))
    if values.shape not in ((1,), (3,)) or (values < 0).any():
        raise SystemExit(f"action_noise_sigma: expected one value or three (steer, accel, "
                         f"brake), each >= 0; got {sigma!r}")
    return NormalActionNoise(np.zeros(3), np.broadcast_to(values, (3,)).copy())


def run_sb3(name: str, seed: int, args, run_dir: Path, record) -> list[dict]:
    import stable_baselines3
    from stable_baselines3.common.callbacks import BaseCallback

    algo, preset, _ = SB3_ENTRIES[name]
    cfg = train_config(preset, args, seed, parse_sets(args.set, name))
    kw = sb3_kwargs(name, args)
    state = read_json(run_dir / "state.json")
    if state and state.get("kwargs") != json.loads(json.dumps(kw)):
        raise SystemExit(f"{run_dir} holds a run with other SB3 settings (they scale with "
                         "--steps unless --sb3-set fixes them); use another --keep")
    if not state or not (run_dir / "model.zip").exists():
        shutil.rmtree(run_dir, ignore_errors=True)
        state = {}
    run_dir.mkdir(parents=True, exist_ok=True)
    done, log = state.get("steps", 0), run_dir / "evals.jsonl"
    logged = read_jsonl(log)
    rows = [r for r in logged if r["steps"] <= done]  # drop rows past the saved model
    if done >= args.steps and rows and rows[-1]["steps"] == done:
        print(f"{name} seed {seed}: finished at {done} env steps, skipped")
        return [curve_row(r) for r in rows]
    if len(rows) < len(logged):
        atomic_write_text(log, "".join(json.dumps(r) + "\n" for r in rows))
    for row in rows:
        record(curve_row(row), quiet=True)
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    if cfg.discrete and cfg.strategy.random_brake is not None:  # SB3 explores by sample()
        d = cfg.env.discrete
        env = RandomBrakeSampling(env, (d.steer, d.accel, d.brake), cfg.strategy.random_brake,
                                  seed=seed)
    eval_seeds = parse_seed_list(cfg.env.eval_track_seeds)
    eval_env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps, evaluation=True,
                        track_seeds=eval_seeds)
    cls = getattr(stable_baselines3, algo)
    if state:
        model = cls.load(run_dir / "model.zip", env=env, device=args.device)
        model._last_obs = None  # a fresh env: start with a reset
    else:
        built = {k: v for k, v in kw.items() if k != "action_noise_sigma"}
        if "action_noise_sigma" in kw:
            built["action_noise"] = sb3_action_noise(kw["action_noise_sigma"])
        model = cls("CnnPolicy", env, seed=seed, device=args.device, verbose=0, **built)
    # as the Trainer after a resume: no updates until the empty replay holds learning_starts
    refill, sb3_train = (kw["learning_starts"] if state else 0), model.train

    def gated_train(gradient_steps: int, batch_size: int = 100) -> None:
        if model.replay_buffer.size() >= refill:
            sb3_train(gradient_steps=gradient_steps, batch_size=batch_size)

    model.train = gated_train
    clock = {"t0": time.perf_counter(), "paused": 0.0}

    def evaluate_now() -> None:
        start = time.perf_counter()
        train_s = state.get("train_wall_s", 0.0) + start - clock["t0"] - clock["paused"]
        res = evaluate(eval_env, lambda o: model.predict(o, deterministic=True)[0],
                       cfg.evaluation_samples, eval_seeds, seed=EVAL_SEED,
                       difficulty=cfg.env.difficulty, action_repeat=cfg.env.action_repeat)
        row = {"steps": model.num_timesteps, **{k: res[k] for k in METRICS},
               "updates": model._n_updates, "train_wall_s": train_s,
               "eval_wall_s": time.perf_counter() - start}
        with open(log, "a") as f:
            f.write(json.dumps({**row, "per_episode": res["per_episode"]}) + "\n")
        model.save(run_dir / "model.tmp.zip", exclude=["train"])
        os.replace(run_dir / "model.tmp.zip", run_dir / "model.zip")
        atomic_write_text(run_dir / "state.json", json.dumps(
            {"steps": row["steps"], "train_wall_s": train_s, "kwargs": kw}))
        clock["paused"] += time.perf_counter() - start
        record(curve_row(row))

    class EvalAtRolloutStart(BaseCallback):
        """Evaluates at the first rollout start (so after that rollout's update) at or past
        each multiple of the eval interval."""

        next = (done // args.eval_interval + 1) * args.eval_interval if args.eval_interval \
            else None

        def _on_training_start(self) -> None:
            clock.update(t0=time.perf_counter(), paused=0.0)

        def _on_rollout_start(self) -> None:
            if self.next is not None and model.num_timesteps >= self.next:
                evaluate_now()
                while self.next <= model.num_timesteps:
                    self.next += args.eval_interval

        def _on_step(self) -> bool:
            return True

    model.learn(total_timesteps=args.steps - done, callback=EvalAtRolloutStart(),
                reset_num_timesteps=not state)
    rows = read_jsonl(log)
    if not rows or rows[-1]["steps"] != model.num_timesteps:
        evaluate_now()
    env.close()
    eval_env.close()
    return [curve_row(r) for r in read_jsonl(log)]


def parser() -> argparse.ArgumentParser:
    listing = "\n".join(f"  {n:14} {d}" for n, (*_, d) in {**ENTRIES, **SB3_ENTRIES}.items())
    class Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
        pass

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=Formatter,
                                 epilog=f"entries (--entries):\n{listing}")
    ap.add_argument("--entries", default=HEADLINE, help="comma list of entries (below)")
    ap.add_argument("--seeds", default="0", help="comma list; every entry runs once per seed (seed-major order)")
    ap.add_argument("--steps", type=int, default=300_000, help="env-step budget per run")
    ap.add_argument("--eval-interval", type=int, default=25_000,
                    help="env steps between evaluations (0: only at the end)")
    ap.add_argument("--eval-episodes", type=int, default=20,
                    help="episodes per evaluation; episode i drives eval track i mod n")
    ap.add_argument("--train-tracks", default="0-49", help="track seeds to train on")
    ap.add_argument("--eval-tracks", default="1000-1019", help="held-out track seeds")
    ap.add_argument("--difficulty", default="normal", choices=("easy", "normal", "hard"),
                    help="the track generator's settings, for training and held-out tracks")
    ap.add_argument("--device", default="cpu", help="cpu or cuda, for every entry")
    ap.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's)")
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
    return ap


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
    names = [n.strip() for n in args.entries.split(",") if n.strip()]
    unknown = [n for n in names if n not in ENTRIES and n not in SB3_ENTRIES]
    if unknown or args.eval_episodes < 1:
        raise SystemExit(f"unknown entries {unknown}; see --help" if unknown
                         else "--eval-episodes must be at least 1")
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    if args.threads:
        torch.set_num_threads(args.threads)
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="pd-learning-"))
    out, png = Path(args.out), Path(args.plot)
    settings = ("steps", "eval_interval", "eval_episodes", "train_tracks", "eval_tracks",
                "difficulty", "device", "threads", "set", "sb3_set")
    results: dict[str, Any] = {
        "benchmark": "learning", "command": " ".join(["python", "benchmarks/learning.py", *argv]),
        "machine": machine(args.device), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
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
