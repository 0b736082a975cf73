"""What a benchmark's figures were measured on, as every JSON under benchmarks/results records it.

Wall-clock figures differ by host far more than by run: the pixel encoder's updates take about
twice as long on a CPU without native bf16, and other work on the machine shows in every
timing. So each benchmark writes this block, and its own keys (library versions, the display)
beside it.
"""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path
from typing import Any

import torch
from pixeldrive.models.encoders import bf16_supported

import pixeldrive


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, or what `platform` knows where there is none."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def commit() -> str | None:
    """The checkout's commit, so a figure can be traced to the code that made it."""
    try:
        git = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).parent, check=False, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return git.stdout.strip() or None


def host(device: str = "cpu") -> dict[str, Any]:
    """The machine block: CPU, its bf16 support, threads, versions, commit and the load now."""
    cuda = device.startswith("cuda") and torch.cuda.is_available()
    return {"cpus": os.cpu_count(), "cpu_model": cpu_model(),
            "native_bf16": bf16_supported(device), "torch": torch.__version__,
            "torch_threads": torch.get_num_threads(), "python": platform.python_version(),
            "platform": platform.platform(), "pixeldrive": pixeldrive.__version__,
            "commit": commit(), "gpu": torch.cuda.get_device_name(0) if cuda else None,
            "load_average_1min_at_start": os.getloadavg()[0]}
