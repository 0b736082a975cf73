"""The big fuzz: thousands of mutated configs, game profiles, `--set` values, checkpoint
meta.json files, dataset manifests and command lines fed to the code that reads them
(`benchmarks/fuzz_cases.py`); prints how many were accepted, refused with one clean error
naming what they reject, refused without naming it, or raised a traceback.

    python benchmarks/fuzz.py                # 6,000 cases (1,000 per target), at most ~5 min
    python benchmarks/fuzz.py --cases 600 --seconds 60

Prints only: it writes nothing into benchmarks/results.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from fuzz_cases import TARGETS, Outcome  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=6000, help="cases in all, split evenly")
    parser.add_argument("--seconds", type=float, default=300.0, help="stop after this long")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")  # old-checkpoint warnings: expected for stripped hashes
    per_target = max(1, args.cases // len(TARGETS))

    counts: dict[str, Counter] = {}
    examples: dict[str, str] = {}
    started = time.perf_counter()
    for k, (name, case) in enumerate(TARGETS.items()):
        counts[name] = Counter()
        t0 = time.perf_counter()
        # an even share of the time left: what a quick target leaves goes to the slow ones
        budget = (args.seconds - (t0 - started)) / (len(TARGETS) - k)
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(per_target):
                if time.perf_counter() - t0 > budget:
                    break
                rng = random.Random(f"{args.seed}-{name}-{i}")
                try:
                    outcome = case(rng, Path(tmp))
                except Exception:  # a failure of the harness itself
                    outcome = Outcome.TRACEBACK
                    examples.setdefault(name, traceback.format_exc(limit=3))
                counts[name][outcome] += 1
        c = counts[name]
        print(f"{name:>10}: {sum(c.values()):5d} cases  {c[Outcome.ACCEPTED]:5d} accepted  "
              f"{c[Outcome.CLEAN]:5d} clean errors  {c[Outcome.UNNAMED]:4d} unnamed  "
              f"{c[Outcome.TRACEBACK]:4d} tracebacks  ({time.perf_counter() - t0:.0f} s)",
              flush=True)
    total = sum(counts.values(), Counter())
    print(f"{'all':>10}: {sum(total.values()):5d} cases  {total[Outcome.ACCEPTED]:5d} accepted  "
          f"{total[Outcome.CLEAN]:5d} clean errors  {total[Outcome.UNNAMED]:4d} unnamed  "
          f"{total[Outcome.TRACEBACK]:4d} tracebacks  in {time.perf_counter() - started:.0f} s")
    for name, text in examples.items():
        print(f"\n{name}:\n{text}")
    return 1 if total[Outcome.TRACEBACK] or total[Outcome.UNNAMED] else 0


if __name__ == "__main__":
    sys.exit(main())
