"""Fit the sim's speed calibration on noisy expert drives and print the `SpeedCalibration` to
store in `pixeldrive.reward.estimator.SIM_SPEED_CALIBRATION`.

    python scripts/fit_speed_calibration.py [--seeds 0-99] [--steps 150]
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

from pixeldrive.reward.calibrate import fit_calibration, seed_range


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=seed_range, default=seed_range("0-99"))
    p.add_argument("--steps", type=int, default=150, help="steps driven per track")
    args = p.parse_args(argv)
    cal = fit_calibration(args.seeds, args.steps)
    print(f"SpeedCalibration(flow_scale={cal.flow_scale}, flow_bias={cal.flow_bias}, "
          f"change_scale={cal.change_scale}, change_bias={cal.change_bias})")
    return 0 if math.isfinite(cal.flow_scale) else 1


if __name__ == "__main__":
    raise SystemExit(main())
