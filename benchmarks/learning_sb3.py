"""The peer in the learning benchmark: stable-baselines3's DQN("CnnPolicy") and
TD3("CnnPolicy") on the same envs, tracks and budget as our entries (settings: learning.py)."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
from learning_common import (
    EVAL_SEED,
    METRICS,
    PICKED,
    curve_row,
    parse_sets,
    read_json,
    train_config,
)

from pixeldrive.config import set_dotted
from pixeldrive.envs.factory import make_env
from pixeldrive.envs.wrappers import RandomBrakeSampling
from pixeldrive.evaluate import evaluate
from pixeldrive.fileio import atomic_write_text, read_jsonl
from pixeldrive.sim.seeds import parse_seed_list

SB3_ENTRIES = {"sb3-dqn": ("DQN", "dqn", "stable-baselines3 DQN('CnnPolicy'), 1053 controls"),
               "sb3-td3": ("TD3", "td3", "stable-baselines3 TD3('CnnPolicy')")}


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
    pick_seeds = parse_seed_list(args.pick_tracks) if args.pick_tracks else None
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
        def drive(seeds: list[int]) -> dict[str, Any]:
            return evaluate(eval_env, lambda o: model.predict(o, deterministic=True)[0],
                            cfg.evaluation_samples, seeds, seed=EVAL_SEED,
                            difficulty=cfg.env.difficulty, action_repeat=cfg.env.action_repeat)

        res = drive(eval_seeds)
        row = {"steps": model.num_timesteps, **{k: res[k] for k in METRICS},
               "updates": model._n_updates, "train_wall_s": train_s}
        if pick_seeds:
            pick = drive(pick_seeds)
            row.update({f"pick_{k}": pick[k] for k in PICKED})
        row["eval_wall_s"] = time.perf_counter() - start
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
