"""Every shipped agent has a Hugging Face style model card, generated from its config.yaml and
eval*.json, whose figures are its eval.json's."""

from __future__ import annotations

import json

import pytest

from pixeldrive.model_card import read_front_matter, shipped_agents, shipped_card
from pixeldrive.saved import resolve

SHIPPED = ["pretrained", "pretrained/d3qn-scratch", "pretrained/td3-scratch", "pretrained/torcs"]


def test_every_shipped_agent_folder_is_carded() -> None:
    assert sorted(shipped_agents()) == sorted(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_the_card_is_the_generated_one_and_quotes_eval_json(name: str) -> None:
    folder = shipped_agents()[name]
    card = (folder / "README.md").read_text()
    # regenerate with `python -m pixeldrive.model_card` after changing an eval.json
    assert card == shipped_card(name, folder)
    meta = read_front_matter(card)
    assert meta["license"] == "mit" and meta["library_name"] == "pixeldrive"
    assert "reinforcement-learning" in meta["tags"] and meta["metrics"]
    results = meta["model-index"][0]["results"]
    evals = [folder / "eval.json", *sorted(folder.glob("eval-*.json"))]
    assert [r["dataset"]["config"] for r in results] == [p.name for p in evals]
    for result, path in zip(results, evals, strict=True):
        shipped = json.loads(path.read_text())
        figures = {m["type"]: m["value"] for m in result["metrics"]}
        if "tracks" in shipped:  # a real game's drive: figures per track
            expected = {f"{t}/{k}": v for t, f in shipped["tracks"].items() for k, v in f.items()
                        if k in ("laps", "mean_speed_kmh", "max_speed_kmh", "seconds")}
            assert shipped["command"] in card
        else:
            expected = {k: shipped[k] for k in ("episodes", "lap_completion_rate",
                                                "mean_progress", "mean_speed", "speed_vs_expert",
                                                "off_track_rate", "mean_return")}
            assert f"| laps completed (share of episodes) | " \
                   f"{shipped['lap_completion_rate']:.2f} |" in card
            assert f"| mean speed (m/s) | {shipped['mean_speed']:.1f} |" in card
            seeds = [r["track_seed"] for r in shipped["per_episode"]]
            mirrored = str(seeds[0]).startswith("m")
            spec = f"{'m' if mirrored else ''}{str(seeds[0]).lstrip('m')}-" \
                   f"{str(seeds[-1]).lstrip('m')}"
            assert (f"pixeldrive eval --checkpoint {name} --track-seeds {spec} --episodes "
                    f"{len(seeds)} --json") in card
        assert figures == expected


def test_a_card_without_front_matter_is_refused() -> None:
    with pytest.raises(ValueError, match="front matter"):
        read_front_matter("# a card\n")


def test_cards_sit_outside_the_hashed_checkpoint_folders() -> None:
    for name, folder in shipped_agents().items():
        assert "README.md" not in {p.name for p in resolve(name).iterdir()}
        assert (folder / "README.md").is_file() and (folder / "config.yaml").is_file()
