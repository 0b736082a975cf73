"""The leaves install under the project's name: a user's own `models/` or `configs/` package
beside their script must not shadow ours."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

USER_SCRIPT = """
import importlib.util, json
import pixeldrive
from pixeldrive.config import load_config
from pixeldrive.games import load_profile
from pixeldrive.saved import load_agent
cfg, agent, ckpt = load_agent("pretrained")
print(json.dumps({
    "ckpt": str(ckpt),
    "preset": load_config("td3").algorithm,
    "game": load_profile("torcs").name,
    "user_models": __import__("models").USER,
    "user_configs": __import__("configs").USER,
}))
"""


@pytest.fixture
def user_project(tmp_path: Path) -> Path:
    for name in ("models", "configs", "capture", "actuation"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text(f"USER = {name!r}\n")
    (tmp_path / "main.py").write_text(USER_SCRIPT)
    return tmp_path


def test_user_packages_named_like_our_leaves_do_not_break_us(user_project: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "main.py"], cwd=user_project, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    line = out.stdout.strip().splitlines()[-1]
    assert '"user_models": "models"' in line and '"user_configs": "configs"' in line
    assert '"preset": "td3"' in line and '"game": "torcs"' in line
    assert str(ROOT / "models" / "pretrained") in line


def test_no_top_level_leaf_is_installed() -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    code = ("import importlib.util, json; print(json.dumps([n for n in "
            "('models', 'configs', 'capture', 'actuation') if importlib.util.find_spec(n)]))")
    # from a folder that holds none of them, so only what is installed could be found
    out = subprocess.run([sys.executable, "-c", code], cwd="/", env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
