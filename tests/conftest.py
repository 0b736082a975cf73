"""Suite-wide settings."""

import torch

# The suite's networks are small: one thread avoids oversubscribing the cores when other
# processes (or parallel test workers) are busy, which slows small ops down several times.
torch.set_num_threads(1)
