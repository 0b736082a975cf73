"""The report plots against env steps and draws the panels a run has data for."""

from __future__ import annotations

import json
from pathlib import Path

from pixeldrive.report import panels, throughput, write_report


def episode(k: int, steps: int, wall: float, loss: float | None, eps: float | None) -> dict:
    return {"episode": k, "steps": steps, "episode_steps": 10, "return": float(k),
            "mean100": float(k), "exploration": eps, "loss": loss, "wall_time": wall}


def test_throughput_is_steps_over_seconds_between_episode_ends() -> None:
    eps = [episode(0, 100, 1.0, None, 1.0), episode(1, 300, 2.0, None, 0.9),
           episode(2, 400, 2.5, None, 0.8), episode(3, 500, 0.5, None, 0.7)]  # a resume
    # (300 − 100) / (2 − 1) = 200; (400 − 300) / 0.5 = 200; the resume's clock went back: none
    assert throughput(eps) == [(300, 200.0), (400, 200.0)]


def test_panels_follow_what_the_run_logged() -> None:
    warmup = [episode(0, 100, 1.0, None, 1.0), episode(1, 200, 2.0, None, 1.0)]
    assert panels(warmup, []) == ["return", "exploration", "throughput"]
    learning = warmup + [episode(2, 300, 3.0, 0.5, 0.9)]
    assert panels(learning, [{"steps": 300}]) == ["return", "evaluation", "loss",
                                                  "exploration", "throughput"]
    assert panels([], []) == ["return"]


def test_a_report_draws_with_every_panel(tmp_path: Path) -> None:
    (tmp_path / "config.yaml").write_text("algorithm: dqn\n")
    rows = [episode(k, 100 * (k + 1), 1.0 + k, 0.1 / (k + 1) if k else None, 1.0 - 0.1 * k)
            for k in range(5)]
    (tmp_path / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (tmp_path / "evals.jsonl").write_text(json.dumps(
        {"steps": 500, "mean_progress": 0.5, "lap_completion_rate": 0.0, "mean_return": 1.0})
        + "\n")
    summary = write_report(tmp_path)
    assert summary["steps"] == 500
    assert (tmp_path / "report.png").stat().st_size > 10_000
