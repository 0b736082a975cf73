"""Model cards in the Hugging Face layout: YAML front matter (licence, library, tags, metrics
with their values), then what the policy is, what it sees and does, how it learned, its
evaluation with the command that reproduces it, and the licence.

One writer for both kinds of card: the README.md beside an exported graph (`pixeldrive export
--format onnx|torchscript`) and the README.md of each shipped agent's folder in
`models/pretrained/` (`python -m pixeldrive.model_card` writes those from each folder's
config.yaml and eval*.json; a test checks the committed cards are what it writes).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import yaml

from .checkpoint import read_meta, resolve_checkpoint
from .config import TrainConfig, validate_config

LICENSE = "mit"  # pyproject.toml's licence: the shipped weights are the project's own
ALGORITHMS = {
    "dqn": "DQN (Mnih et al. 2015): a Q network over the discrete action table, a target "
           "network, experience replay.",
    "ddqn": "Double DQN: DQN whose target picks the action with the online network and values "
            "it with the target network.",
    "d3qn": "D3QN: double DQN with a dueling head (a state value plus per-action advantages).",
    "ddpg": "DDPG (Lillicrap et al. 2016): a deterministic actor and a Q critic over "
            "continuous controls.",
    "td3": "TD3 (Fujimoto et al. 2018): DDPG with twin critics, delayed actor updates and "
           "target policy smoothing.",
}
EVAL_LINES = (("episodes", "evaluation episodes", "{:.0f}"),
              ("lap_completion_rate", "laps completed (share of episodes)", "{:.2f}"),
              ("mean_progress", "mean progress (laps)", "{:.3f}"),
              ("mean_speed", "mean speed (m/s)", "{:.1f}"),
              ("speed_vs_expert", "speed vs the scripted expert", "{:.3f}"),
              ("off_track_rate", "off-road rate", "{:.2f}"),
              ("mean_return", "mean return", "{:.1f}"))
# the figures of a real-game drive (models/pretrained/torcs/eval.json's `tracks`)
GAME_LINES = (("laps", "laps counted by the HUD", "{:.0f}"),
              ("mean_speed_kmh", "mean speed (km/h)", "{:.1f}"),
              ("max_speed_kmh", "top speed (km/h)", "{:.1f}"),
              ("seconds", "seconds driven", "{:.1f}"))


def pretrained_root() -> Path:
    from . import models

    return Path(models.__file__).resolve().parent / "pretrained"


def shipped_agents() -> dict[str, Path]:
    """`--checkpoint` name → folder of each shipped agent (the folders with a config.yaml)."""
    root = pretrained_root()
    found = {"pretrained": root}
    found.update({f"pretrained/{p.parent.name}": p.parent
                  for p in sorted(root.glob("*/config.yaml"))})
    return found


def seeds_spec(seeds: list[int | str]) -> str:
    """`--track-seeds` for a list of seeds: `1000-1019`, `m1000-1019` where they run on."""
    mirrored = all(isinstance(s, str) and s.startswith("m") for s in seeds)
    numbers = [int(str(s).lstrip("m")) for s in seeds]
    if numbers and numbers == list(range(numbers[0], numbers[0] + len(numbers))) and (
            mirrored or all(isinstance(s, int) for s in seeds)):
        prefix = "m" if mirrored else ""
        return f"{prefix}{numbers[0]}-{numbers[-1]}" if len(numbers) > 1 else f"{seeds[0]}"
    return ",".join(map(str, seeds))


def eval_command(name: str, evaluation: dict[str, Any]) -> str | None:
    """The command whose `--json` line is this evaluation, where it says enough to tell."""
    if evaluation.get("command"):
        return str(evaluation["command"])
    rows = evaluation.get("per_episode") or []
    if not rows:
        return None
    spec = seeds_spec([r["track_seed"] for r in rows])
    return (f"pixeldrive eval --checkpoint {name} --track-seeds {spec} "
            f"--episodes {len(rows)} --json")


def metric_rows(evaluation: dict[str, Any]) -> list[tuple[str, str, Any, str]]:
    """(metric id, label, exact value, value as the table shows it) of one evaluation."""
    if "tracks" in evaluation:
        return [(f"{track}/{key}", f"{track}: {label}", figures[key], fmt.format(figures[key]))
                for track, figures in evaluation["tracks"].items()
                for key, label, fmt in GAME_LINES if figures.get(key) is not None]
    return [(key, label, evaluation[key], fmt.format(evaluation[key]))
            for key, label, fmt in EVAL_LINES if evaluation.get(key) is not None]


def front_matter(cfg: TrainConfig, name: str,
                 evaluations: list[tuple[str, dict[str, Any]]]) -> str:
    """The YAML block Hugging Face reads: licence, library, tags, and a model-index holding
    each evaluation's figures exactly as its JSON has them."""
    results = []
    for source, evaluation in evaluations:
        rows = evaluation.get("per_episode") or []
        split = (seeds_spec([r["track_seed"] for r in rows]) if rows
                 else ",".join(evaluation.get("tracks", {})) or "last evaluation")
        results.append({
            "task": {"type": "reinforcement-learning", "name": "reinforcement-learning"},
            "dataset": {"name": evaluation.get("game", "pixeldrive/Race-v0"),
                        "type": "pixeldrive/Race-v0" if "game" not in evaluation else "screen",
                        "split": split, "config": source},
            "metrics": [{"type": key, "name": label, "value": value}
                        for key, label, value, _ in metric_rows(evaluation)]})
    algo = cfg.algorithm
    data = {"license": LICENSE, "library_name": "pixeldrive",
            "tags": ["reinforcement-learning", "deep-reinforcement-learning", "driving",
                     "pixels", "gymnasium", "pixeldrive", algo,
                     *(["imitation-learning"] if cfg.demonstrations else [])],
            "pipeline_tag": "reinforcement-learning",
            "metrics": sorted({key for _, e in evaluations for key, *_ in metric_rows(e)}),
            "model-index": [{"name": name.replace("/", "-"), "results": results}]}
    return "---\n" + yaml.safe_dump(data, sort_keys=False, allow_unicode=True) + "---\n"


def read_front_matter(card: str) -> dict[str, Any]:
    """The YAML front matter of a card (what `front_matter` wrote)."""
    head, sep, _ = card.removeprefix("---\n").partition("\n---\n")
    if not card.startswith("---\n") or not sep:
        raise ValueError("the card has no YAML front matter (--- … ---) at its top")
    return yaml.safe_load(head)


def model_card(cfg: TrainConfig, meta: dict[str, Any], ckpt: Path, obs_shape: tuple[int, ...],
               pixels: bool, evaluations: list[tuple[str, dict[str, Any]]], name: str,
               graph: Path | None = None) -> str:
    """A card for the checkpoint `ckpt` (`name`: how `--checkpoint` names it); with `graph`,
    the card of that exported ONNX/TorchScript file, with its inputs, outputs and use."""
    e, discrete = cfg.env, meta.get("n_actions") is not None
    counters = meta.get("counters") or {}
    steps, demos = counters.get("steps", 0), counters.get("demo_steps", 0)
    trained = (f"for {steps:,} env steps ({counters.get('updates', 0):,} updates)" if steps
               else "without env steps") + (f", from {demos:,} demonstrated transitions"
                                            if demos else "")
    shape = ", ".join(["N", *map(str, obs_shape)])
    obs_line = (f"uint8 `({shape})`, 0..255: the last {e.stack} frames of the "
                f"{e.camera} camera, gray, {e.size}×{e.size} (`pixeldrive.envs.preprocess."
                "preprocess_frame`), oldest first — exactly Race-v0's observation" if pixels else
                f"float32 `({shape})`, the sim's low-dimensional state (obs_type: state)")
    if discrete:
        d = e.discrete
        action_lines = [
            f"`Discrete({meta['n_actions']})`, one index per (steer, accel, brake) of a table: "
            f"`index = (i_steer · {d.accel} + i_accel) · {d.brake} + i_brake`, with steer "
            f"`linspace(-1, 1, {d.steer})[i_steer]` (0 = full left), accel "
            f"`linspace(0, 1, {d.accel})[i_accel]`, brake `linspace(0, 1, {d.brake})[i_brake]` "
            "(`pixeldrive.envs.wrappers.Discretize1053`)."]
    else:
        action_lines = ["`Box([-1, 0, 0], [1, 1, 1])` float32: steer (−1 full left … 1 full "
                        "right), accel (0..1), brake (0..1) — Race-v0's action."]
    title = f"`{graph.name}`" if graph else f"`--checkpoint {name}`"
    # a policy made for a game states what it drives, and whether its config is that of a
    # sim checkpoint it started from (eval.json's `started_from_sim`)
    game = next((ev["game"] for _, ev in evaluations if ev.get("game")), None)
    from_sim = any(ev.get("started_from_sim") for _, ev in evaluations)
    intro = (f"A {cfg.algorithm.upper()} driving policy of pixeldrive for {game}, from pixels "
             + (f"alone. Its network and config come from the sim checkpoint it started from "
                f"(`pixeldrive/Race-v0`, {e.difficulty} tracks {e.track_seeds}, {trained}); how "
                "it was made for the game:" if from_sim else "alone, learned on the game's own "
                "frames; how it was made:") if game else
             f"A {cfg.algorithm.upper()} driving policy of pixeldrive, trained on the built-in "
             f"sim (`pixeldrive/Race-v0`, {e.difficulty} tracks {e.track_seeds}) {trained}"
             + (". It drives from pixels alone." if pixels else ", from the sim's state vector."))
    lines = [front_matter(cfg, name, evaluations),
             f"# pixeldrive {cfg.algorithm} policy ({title})", "", intro,
             *[f"\n{ev['policy']}." for _, ev in evaluations if ev.get("policy")],
             "", "## Algorithm", "", ALGORITHMS.get(cfg.algorithm, cfg.algorithm), "",
             f"Network: the Mnih conv encoder at width {cfg.network.width:g} into "
             f"{cfg.network.features} features, a hidden layer of {cfg.network.hidden}"
             + (", dueling head." if cfg.network.dueling else "."), "",
             "## Observation and action spaces", "", f"- observation: {obs_line}.",
             f"- action: {action_lines[0]}", ""]
    if graph is not None:
        lines += graph_sections(meta, obs_shape, pixels, discrete, obs_line, graph, ckpt)
    lines += training_sections(cfg, ckpt, meta, trained, game=bool(game) and not from_sim)
    lines += evaluation_sections(name, evaluations)
    lines += ["## Licence", "",
              f"{LICENSE.upper()}, as pixeldrive itself (`license` in its pyproject.toml).", ""]
    return "\n".join(lines)


def graph_sections(meta: dict[str, Any], obs_shape: tuple[int, ...], pixels: bool,
                   discrete: bool, obs_line: str, graph: Path, ckpt: Path) -> list[str]:
    if discrete:
        out_lines = [
            f"- `q_values`: float32 `(N, {meta['n_actions']})`, one Q value per discrete action.",
            "- `action`: int64 `(N,)`, the argmax of `q_values` (the greedy action).", "",
            f"`action_table.csv` lists all {meta['n_actions']} index → controls rows.",
        ]
    else:
        out_lines = ["- `controls`: float32 `(N, 3)`: steer (−1 full left … 1 full right), "
                     "accel (0..1), brake (0..1) — Race-v0's action."]
    dims = ", ".join(map(str, obs_shape))
    dtype = "uint8" if pixels else "float32"
    run = ("python -c \"import onnxruntime as ort, numpy as np; "
           "s = ort.InferenceSession('policy.onnx'); "
           f"print(s.run(None, {{'obs': np.zeros((1, {dims}), np.{dtype})}}))\""
           if graph.suffix == ".onnx" else
           "python -c \"import torch; m = torch.jit.load('policy.pt'); "
           f"print(m(torch.zeros(1, {dims}, dtype=torch.{dtype})))\"")
    return [f"Exported from `{meta.get('exported_from', str(ckpt))}`: the policy network alone "
            "(no critic, target networks or optimizer state), float32.", "",
            "## Inputs", "", f"- `obs`: {obs_line}. Scaling by 1/255 happens inside the graph."
            if pixels else f"- `obs`: {obs_line}.", "",
            "## Outputs", "", *out_lines, "", "## Use", "", "```", run, "```", "",
            "To drive the sim with it: `pixeldrive.export.onnx_policy(DIR)` gives an "
            "`act(obs)` for `pixeldrive.episodes.run_episodes`. In pixeldrive itself the "
            "safetensors checkpoint is what `pixeldrive eval` and `pixeldrive play` load.", ""]


def training_sections(cfg: TrainConfig, ckpt: Path, meta: dict[str, Any],
                      trained: str, game: bool = False) -> list[str]:
    demo = cfg.demonstrations
    data = (f"Demonstrations: `{demo.dataset}` ({demo.pretrain_updates:,} behaviour-cloning "
            f"updates at batch {demo.batch_size}" + (", seeding the replay" if demo.seed_replay
                                                     else "") + ")." if demo else
            "No demonstrations: the agent's own experience only.")
    train = {k: v for k, v in cfg.model_dump(mode="json").items()
             if k in ("algorithm", "total_steps", "seed", "discount_factor", "network",
                      "replay_memory", "start_training_at", "demonstrations")}
    # a game's agent cloned without env steps never drove the sim its config names
    where = (f"Cloning only, no env step: the sim env its config names (tracks "
             f"{cfg.env.track_seeds}) only sizes the networks. "
             if game and cfg.total_steps == 0 else
             f"Tracks {cfg.env.track_seeds} ({cfg.env.difficulty}, `{cfg.env.start}` starts, "
             f"reward `{cfg.env.reward}`, action repeat {cfg.env.action_repeat}), {trained}. ")
    return ["## Training", "", where + data, "",
            f"Trained as `{meta.get('exported_from', str(ckpt))}`; the main fields of its "
            "config (all of them in `config.yaml`):", "",
            "```yaml", yaml.safe_dump(train, sort_keys=False).rstrip(), "```", ""]


def evaluation_sections(name: str, evaluations: list[tuple[str, dict[str, Any]]]) -> list[str]:
    lines: list[str] = []
    for source, evaluation in evaluations:
        rows = evaluation.get("per_episode") or []
        where = (f"tracks {seeds_spec([r['track_seed'] for r in rows])}, grid start, no "
                 "exploration" if rows else evaluation.get("game", "the run's last evaluation"))
        lines += [f"## Evaluation (`{source}`)", "", f"{where}:", "",
                  "| figure | value |", "|---|---|",
                  *(f"| {label} | {shown} |" for _, label, _, shown in metric_rows(evaluation)),
                  ""]
        if evaluation.get("note") or any(t.get("note") for t in
                                         evaluation.get("tracks", {}).values()):
            lines += [f"- {track}: {t['note']}" for track, t in evaluation["tracks"].items()
                      if t.get("note")] + [""]
        command = eval_command(name, evaluation)
        if command:
            lines += ["Reproduce it with:", "", "```", command, "```", ""]
    return lines


def shipped_card(name: str, folder: Path) -> str:
    """The card of a shipped agent's folder, from its config.yaml, eval*.json and the
    checkpoint's meta.json (the checkpoint folder itself stays as hashed)."""
    cfg = validate_config(yaml.safe_load((folder / "config.yaml").read_text()),
                          str(folder / "config.yaml"))
    ckpt = resolve_checkpoint(folder)
    meta = read_meta(ckpt)
    files = [folder / "eval.json", *sorted(folder.glob("eval-*.json"))]
    evaluations = [(f.name, json.loads(f.read_text())) for f in files if f.is_file()]
    return model_card(cfg, meta, ckpt, tuple(meta["obs_shape"]), cfg.env.obs_type == "pixels",
                      evaluations, name)


def write_shipped_cards() -> list[Path]:
    """Write README.md beside each shipped agent's config.yaml; returns the files written."""
    from .fileio import atomic_write_text

    written = []
    for name, folder in shipped_agents().items():
        atomic_write_text(folder / "README.md", shipped_card(name, folder))
        written.append(folder / "README.md")
    return written


if __name__ == "__main__":
    for path in write_shipped_cards():
        print(path, file=sys.stderr)
