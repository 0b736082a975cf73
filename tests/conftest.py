"""Suite-wide settings."""

import os

import torch
from hypothesis import settings

# The suite's networks are small: one thread avoids oversubscribing the cores when other
# processes (or parallel test workers) are busy, which slows small ops down several times.
torch.set_num_threads(1)

# CI runs the same examples every time (a red build is then reproducible, never a new random
# draw), and a loaded CI machine has no per-example deadline to miss. HYPOTHESIS_PROFILE picks
# another profile by name.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev")
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))
