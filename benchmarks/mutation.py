"""Mutation testing over a fixed list of plausible bugs: does the suite notice each one?

Every mutant is one exact snippet of one file and its replacement, with the few test paths
that should fail on it. The repository is copied once into a temporary folder (the working
tree is never touched); each mutant is applied there, the named tests run with
``pytest -x -q``, and the file is restored. A snippet that is no longer in its file stops the
run: the list must follow refactors, not silently skip them.

    python benchmarks/mutation.py            # all mutants, ~5 min on two cores
    python benchmarks/mutation.py -k td3     # only mutants whose name contains "td3"

Prints a table and the kill ratio; writes ``benchmarks/results/mutation.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from pixeldrive.fileio import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "mutation.json"
# the leaves install as pixeldrive.<name> from top-level folders (package-dir mapping)
LEAVES = ("models", "capture", "actuation", "configs")

KNOWN = "tests/agents/test_targets_known.py"
REWARD = "tests/reward/test_reward_formula_known.py"
CHECKSUMS = "tests/data/test_checksums.py"
GRID = "tests/sim/test_discretize_uneven.py"


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    original: str
    replacement: str
    tests: tuple[str, ...]
    # why the suite cannot kill it, for a mutant expected to survive
    survives_because: str | None = None


MUTANTS = [
    # -- the DQN family ------------------------------------------------------------------------
    Mutant("ddqn-target-picks-next-action", "pixeldrive/agents/dqn.py",
           'best = self.online(b["next_obs"]).argmax(dim=1, keepdim=True)',
           'best = next_target.argmax(dim=1, keepdim=True)', (KNOWN,)),
    Mutant("dqn-max-of-online", "pixeldrive/agents/dqn.py",
           "best = next_target.argmax(dim=1, keepdim=True)",
           'best = self.online(b["next_obs"]).argmax(dim=1, keepdim=True)', (KNOWN,)),
    Mutant("dqn-no-discount", "pixeldrive/agents/dqn.py",
           'y = b["rewards"] + b["discounts"] * next_q', 'y = b["rewards"] + next_q', (KNOWN,)),
    Mutant("huber-is-mse", "pixeldrive/agents/base.py",
           "return nn.functional.smooth_l1_loss(prediction, target)",
           "return nn.functional.mse_loss(prediction, target)", (KNOWN,)),
    Mutant("dueling-max-advantage", "models/heads.py",
           "return value + advantage - advantage.mean(dim=1, keepdim=True)",
           "return value + advantage - advantage.max(dim=1, keepdim=True).values", (KNOWN,)),
    Mutant("soft-update-wrong-way", "pixeldrive/agents/base.py",
           "t.lerp_(o, tau)", "t.lerp_(o, 1 - tau)",
           ("tests/training/test_training_targets.py::test_soft_target_update_is_polyak_averaging",)),
    # -- DDPG and TD3 ----------------------------------------------------------------------------
    Mutant("ddpg-target-on-obs", "pixeldrive/agents/ddpg.py",
           'y = b["rewards"] + b["discounts"] * self._target_value(b["next_obs"])',
           'y = b["rewards"] + b["discounts"] * self._target_value(b["obs"])', (KNOWN,)),
    Mutant("ddpg-target-online-actor", "pixeldrive/agents/ddpg.py",
           "next_a = t.actor.act_from_features(actor_f)",
           "next_a = self.ac.actor.act_from_features(actor_f)", (KNOWN,)),
    Mutant("actor-ascends-minus-q", "pixeldrive/agents/ddpg.py",
           "loss = -q.mean()\n", "loss = q.mean()\n", (KNOWN,)),
    Mutant("td3bc-weight-ignored", "pixeldrive/agents/ddpg.py",
           "+ self.bc_weight * bc", "+ bc", (KNOWN,)),
    Mutant("td3bc-q-not-normalised", "pixeldrive/agents/ddpg.py",
           "loss = -q.mean() / q.abs().mean().detach().clamp_min(1e-6)", "loss = -q.mean()",
           (KNOWN,)),
    Mutant("td3-no-twin-min", "pixeldrive/agents/td3.py",
           "return torch.min(q1, q2).squeeze(1)", "return q1.squeeze(1)", (KNOWN,)),
    Mutant("td3-twin-max", "pixeldrive/agents/td3.py",
           "return torch.min(q1, q2).squeeze(1)", "return torch.max(q1, q2).squeeze(1)",
           (KNOWN,)),
    Mutant("td3-noise-unclipped", "pixeldrive/agents/td3.py",
           "(torch.randn_like(next_a) * p.policy_noise).clamp(-p.noise_clip, p.noise_clip)",
           "(torch.randn_like(next_a) * p.policy_noise)", (KNOWN,)),
    Mutant("td3-actor-on-second-critic", "pixeldrive/agents/td3.py",
           "return self.ac.critic.q1_from_features(f, actions)",
           "return self.ac.critic.q_from_features(f, actions)[1]", (KNOWN,)),
    Mutant("td3-no-policy-delay", "pixeldrive/agents/td3.py",
           "return self.updates % self.cfg.td3.policy_delay == 0", "return True", (KNOWN,)),
    # -- replay ------------------------------------------------------------------------------------
    Mutant("n-step-discount-off-by-one", "pixeldrive/agents/replay.py",
           "self.gamma**k * self._rewards[later_slots]",
           "self.gamma**(k - 1) * self._rewards[later_slots]", (KNOWN,)),
    Mutant("n-step-crosses-episodes", "pixeldrive/agents/replay.py",
           "running &= self._episode[later_slots] == episode",
           "running &= self._episode[later_slots] >= 0", (KNOWN,)),
    Mutant("bootstrap-discount-one-step", "pixeldrive/agents/replay.py",
           "discounts = np.where(terminated, 0.0, self.gamma**steps)",
           "discounts = np.where(terminated, 0.0, self.gamma)", (KNOWN,)),
    Mutant("truncation-kills-bootstrap", "pixeldrive/agents/replay.py",
           "self._terminated[slot] = bool(terminated)",
           "self._terminated[slot] = bool(terminated or truncated)", (KNOWN,)),
    Mutant("mirror-keeps-the-action", "pixeldrive/agents/augment.py",
           "actions[flip] = mirror_action(actions[flip])", "pass",
           ("tests/agents/test_replay.py::"
            "test_random_flip_mirrors_half_the_transitions_frames_and_action_together",)),
    # -- wrappers ------------------------------------------------------------------------------------
    Mutant("index-of-strides-swapped", "pixeldrive/envs/wrappers.py",
           "return (i_s * self.shape[1] + i_a) * self.shape[2] + i_b",
           "return (i_s * self.shape[2] + i_a) * self.shape[1] + i_b", (GRID,)),
    Mutant("mirror-map-wrong-stride", "pixeldrive/envs/wrappers.py",
           "i_steer, rest = np.divmod(i, self.shape[1] * self.shape[2])",
           "i_steer, rest = np.divmod(i, self.shape[1] * self.shape[1])", (GRID,)),
    Mutant("brake-weights-uniform-brake", "pixeldrive/envs/wrappers.py",
           "per_brake[0] = 1.0 - random_brake", "per_brake[0] = random_brake / (n_brake - 1)",
           ("tests/agents/test_exploration.py::"
            "test_random_brake_weights_random_actions_over_the_control_grid",)),
    Mutant("epsilon-floor-ignored", "pixeldrive/agents/exploration.py",
           "if value <= self.min_epsilon + _FLOOR_TOLERANCE:", "if False:",
           ("tests/agents/test_exploration.py",)),
    # -- rewards -------------------------------------------------------------------------------------
    # one formula serves the sim's reward and the estimator's (reward/formula.py)
    Mutant("reward-no-sin-term", "pixeldrive/reward/formula.py",
           "return v * math.cos(angle) - abs(v * math.sin(angle)) - v * abs(track_pos)",
           "return v * math.cos(angle) - v * abs(track_pos)", (REWARD,)),
    Mutant("reward-signed-offset", "pixeldrive/reward/formula.py",
           "- v * abs(track_pos)", "- v * track_pos", (REWARD,)),
    Mutant("sim-offroad-pays", "pixeldrive/envs/race.py",
           'if reason == "off_track":\n            reward = -self.offroad_penalty',
           'if reason == "off_track":\n            reward = self.offroad_penalty',
           ("tests/sim/test_sim_env.py::test_leaving_the_road_terminates_with_the_penalty",)),
    Mutant("estimator-speed-not-in-units", "pixeldrive/reward/estimator.py",
           "reward = float(self.formula(speed / self.speed_unit, self._angle,",
           "reward = float(self.formula(speed, self._angle,", (REWARD,)),
    # -- datasets ------------------------------------------------------------------------------------
    Mutant("columns-without-checksums", "pixeldrive/data/writer.py",
           "fletcher32=chunks is not None,", "fletcher32=False,", (CHECKSUMS,)),
    Mutant("frames-without-checksums", "pixeldrive/data/writer.py",
           "compression_opts=COMPRESSION_LEVEL, fletcher32=True)",
           "compression_opts=COMPRESSION_LEVEL, fletcher32=False)", (CHECKSUMS,)),
    Mutant("terminations-stored-as-truncations", "pixeldrive/data/writer.py",
           '_small(f, "terminations", np.asarray(self._terms, np.bool_))',
           '_small(f, "terminations", np.asarray(self._truncs, np.bool_))',
           ("tests/data/test_data_roundtrip.py",)),
    Mutant("reader-accepts-an-early-end", "pixeldrive/data/reader.py",
           "if ep.steps and (not ends[-1] or ends[:-1].any()):",
           "if ep.steps and not ends[-1]:", ("tests/data",)),
    # -- checkpoints ---------------------------------------------------------------------------------
    Mutant("prune-ignores-pinned", "pixeldrive/checkpoint.py",
           "doomed = [n for n in steps[:-keep] if n not in pinned]",
           "doomed = steps[:-keep]", ("tests/training/test_training_checkpoints.py",)),
    Mutant("latest-names-nothing", "pixeldrive/checkpoint.py",
           'atomic_write_text(directory / "latest", name + "\\n")',
           'atomic_write_text(directory / "latest", "\\n")',
           ("tests/training/test_training_checkpoints.py",)),
    # -- actuation safety ----------------------------------------------------------------------------
    Mutant("steer-rate-unlimited", "actuation/base.py",
           "step = min(max(target.steer - previous, -max_step), max_step)",
           "step = target.steer - previous", ("tests/actuation/test_actuation_base.py",)),
    Mutant("backwards-clock-grants-a-move", "actuation/base.py",
           "elapsed = max(now - self._last_time, 0.0)", "elapsed = abs(now - self._last_time)",
           ("tests/actuation/test_actuation_base.py",)),
    Mutant("controls-unclipped", "actuation/controls.py",
           "kwargs[name] = min(max(_as_finite_float(name, raw), low), high)",
           "kwargs[name] = _as_finite_float(name, raw)",
           ("tests/actuation/test_actuation_base.py", "tests/actuation/test_actuation_controls.py")),
    Mutant("close-skips-neutral", "actuation/base.py",
           "            try:\n                self.neutral()\n            finally:",
           "            try:\n                pass\n            finally:",
           ("tests/actuation/test_actuation_base.py",)),
    Mutant("release-all-skips-neutral", "actuation/safety.py",
           "        try:\n            actuator.neutral()\n        except Exception as exc:\n"
           '            log.error("could not return',
           "        try:\n            pass\n        except Exception as exc:\n"
           '            log.error("could not return',
           ("tests/actuation/test_actuation_base.py",)),
]


def copy_repo(dest: Path) -> None:
    """The tracked and untracked (not ignored) files, as they are in the working tree."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                            check=True, capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        src = ROOT / rel
        if src.is_file() and not rel.startswith("models/pretrained/"):
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    # an installed checkout maps pixeldrive.models etc. to the original folders; links inside
    # the copied package make imports find the copied (mutated) leaves first
    for leaf in LEAVES:
        (dest / "pixeldrive" / leaf).symlink_to(Path("..") / leaf)


def run_tests(copy: Path, tests: tuple[str, ...], timeout: float) -> tuple[bool, float, str]:
    """Whether the tests pass in `copy`, the seconds they took, and the first failure."""
    env = {**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1"}
    t = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p",
                               "no:cacheprovider", *tests], cwd=copy, env=env,
                              capture_output=True, timeout=timeout)
        passed = done.returncode == 0
        lines = done.stdout.decode(errors="replace").splitlines()
        failed = next((line for line in lines if line.startswith(("FAILED", "ERROR"))), "")
    except subprocess.TimeoutExpired:
        passed, failed = False, "timed out"  # a mutant that hangs the tests is caught by them
    return passed, time.perf_counter() - t, failed


def check_imports_come_from(copy: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1"}
    probe = ("import pixeldrive.agents.dqn as a, pixeldrive.models.heads as h, "
             "pixeldrive.actuation.base as b; print(a.__file__, h.__file__, b.__file__)")
    out = subprocess.run([sys.executable, "-c", probe], cwd=copy, env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    outside = [p for p in out if not Path(p).resolve().is_relative_to(copy.resolve())]
    if outside:
        raise SystemExit(f"the copy imports code from outside it: {outside}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-k", default="", help="only mutants whose name contains this")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per mutant")
    args = parser.parse_args()
    chosen = [m for m in MUTANTS if args.k in m.name]
    with tempfile.TemporaryDirectory(prefix="pixeldrive-mutation-") as tmp:
        copy = Path(tmp)
        copy_repo(copy)
        check_imports_come_from(copy)
        for m in chosen:  # every snippet first: a refactor shows before anything runs
            text = (copy / m.file).read_text()
            if text.count(m.original) != 1:
                raise SystemExit(f"{m.name}: the snippet occurs {text.count(m.original)} "
                                 f"times in {m.file} (expected once): update MUTANTS")
        # the clean copy must pass every selection, or "killed" would mean nothing
        selected = tuple(sorted({t for m in chosen for t in m.tests}))
        passed, seconds, failed = run_tests(copy, selected, args.timeout * 2)
        if not passed:
            raise SystemExit(f"the unmutated tests fail: {failed}")
        print(f"baseline: the {len(selected)} selections pass unmutated ({seconds:.0f} s)")
        rows = []
        for m in chosen:
            path = copy / m.file
            original = path.read_text()
            path.write_text(original.replace(m.original, m.replacement))
            try:
                passed, seconds, failed = run_tests(copy, m.tests, args.timeout)
            finally:
                path.write_text(original)
            rows.append({"name": m.name, "file": m.file, "tests": list(m.tests),
                         "killed": not passed, "failed": failed, "seconds": round(seconds, 1),
                         "survives_because": m.survives_because})
            print(f"{'killed  ' if not passed else 'SURVIVED'} {seconds:6.1f} s  {m.name}  "
                  f"{failed}", flush=True)
    killed = sum(r["killed"] for r in rows)
    ratio = killed / max(len(rows), 1)
    print(f"\n{'mutant':<40} {'file':<34} result")
    for r in rows:
        print(f"{r['name']:<40} {r['file']:<34} {'killed' if r['killed'] else 'survived'}")
    print(f"\nkilled {killed} of {len(rows)} mutants: {ratio:.0%}")
    survivors = [r for r in rows if not r["killed"]]
    for r in survivors:
        print(f"  survived: {r['name']} — {r['survives_because'] or 'unexplained'}")
    if not args.k:
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(RESULTS, json.dumps({"mutants": rows, "killed": killed,
                                               "total": len(rows), "kill_ratio": ratio},
                                              indent=2) + "\n")
    return 0 if all(r["killed"] or r["survives_because"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
