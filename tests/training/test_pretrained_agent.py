"""The shipped agent (`--checkpoint pretrained`) loads without the run it came from and drives."""

import json

import pytest

from pixeldrive.cli import main
from pixeldrive.policy import load_agent, resolve


def test_the_shipped_agent_is_small_and_says_what_it_is():
    ckpt = resolve("pretrained")
    size = sum(f.stat().st_size for f in ckpt.iterdir())
    assert size <= 20 * 2**20
    cfg, agent, _ = load_agent("pretrained")
    assert cfg.algorithm == "td3" and cfg.env.size == 128 and cfg.env.stack == 4
    shipped = json.loads((ckpt.parent / "eval.json").read_text())
    assert shipped["episodes"] == 20 and shipped["lap_completion_rate"] >= 0.9


@pytest.mark.timeout(300)
def test_the_shipped_agent_laps_held_out_tracks(capsys):
    capsys.readouterr()
    assert main(["eval", "--checkpoint", "pretrained", "--track-seeds", "1000,1005,1010",
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["episodes"] == 3
    # each of these laps is completed in the shipped eval; allow one miss for arithmetic that
    # differs on a CPU without bf16
    assert result["lap_completion_rate"] >= 2 / 3
    assert result["speed_vs_expert"] > 0.8
