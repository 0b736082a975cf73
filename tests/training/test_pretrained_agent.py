"""The shipped agents (`--checkpoint pretrained`, made by imitation, and
`pretrained/d3qn-scratch` and `pretrained/td3-scratch`, learned from scratch) load without the runs they came from and drive."""

import json

import pytest

from pixeldrive.cli import main
from pixeldrive.saved import load_agent, resolve
from pixeldrive.sim.track import mirrored_base

SHIPPED = [("pretrained", "td3"), ("pretrained/d3qn-scratch", "d3qn"),
           ("pretrained/td3-scratch", "td3")]


@pytest.mark.parametrize(("name", "algorithm"), SHIPPED)
def test_the_shipped_agent_is_small_and_says_what_it_is(name, algorithm):
    ckpt = resolve(name)
    size = sum(f.stat().st_size for f in ckpt.iterdir())
    assert size <= 20 * 2**20
    cfg, agent, _ = load_agent(name)
    assert cfg.algorithm == algorithm and cfg.env.size == 128 and cfg.env.stack == 4
    shipped = json.loads((ckpt.parent / "eval.json").read_text())
    assert shipped["episodes"] == 20 and shipped["lap_completion_rate"] >= 0.9


@pytest.mark.timeout(300)
def test_the_default_agent_laps_mirrored_held_out_tracks_too(capsys):
    """`pretrained` learned on tracks both ways round; right-hand hairpins do not stop it."""
    shipped = json.loads((resolve("pretrained").parent / "eval-mirrored.json").read_text())
    assert shipped["episodes"] == 20 and shipped["lap_completion_rate"] >= 0.9
    assert all(mirrored_base(r["track_seed"]) for r in shipped["per_episode"])
    capsys.readouterr()
    assert main(["eval", "--checkpoint", "pretrained", "--track-seeds", "m1000,m1005,m1010",
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["episodes"] == 3 and result["lap_completion_rate"] >= 2 / 3
    assert result["speed_vs_expert"] > 0.8


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", [name for name, _ in SHIPPED])
def test_the_shipped_agent_laps_held_out_tracks(name, capsys):
    capsys.readouterr()
    assert main(["eval", "--checkpoint", name, "--track-seeds", "1000,1005,1010",
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["episodes"] == 3
    # each of these laps is completed in the shipped eval; allow one miss for arithmetic that
    # differs on a CPU without bf16
    assert result["lap_completion_rate"] >= 2 / 3
    assert result["speed_vs_expert"] > 0.8


@pytest.mark.timeout(300)
def test_play_shows_the_shipped_agent_lapping_a_held_out_track(tmp_path, capsys):
    import torch

    capsys.readouterr()
    video = tmp_path / "lap.mp4"
    before = torch.get_num_threads()
    try:
        assert main(["play", "--source", "sim", "--checkpoint", "pretrained", "--track-seed",
                     "1005", "--video", str(video), "--threads", "2"]) == 0
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
    out = capsys.readouterr().err
    assert "episode 0: track 1005  lap " in out and "lap —" not in out
    assert "end: laps" in out, out  # the lap was completed, not cut short
    assert video.stat().st_size > 10_000
    with pytest.raises(SystemExit):
        main(["play", "--source", "sim", "--checkpoint", "pretrained", "--threads", "0"])
    assert "--threads" in capsys.readouterr().err
