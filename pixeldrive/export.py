"""A checkpoint's policy as a file other runtimes load: ONNX or TorchScript, with a model card.

The exported graph is the policy network alone, preprocessing included: it takes the stacked
observation exactly as the env gives it (`uint8`, `(N, 4, 128, 128)`, 0..255; the network
divides by 255 itself) and returns

* continuous agents (DDPG, TD3): `controls`, `(N, 3)` float32 (steer −1..1, accel 0..1,
  brake 0..1);
* Q networks (the DQN family): `q_values`, `(N, n_actions)` float32, and `action`, `(N,)`
  int64, their argmax; `action_table.csv` beside it maps an index to (steer, accel, brake).

Beside the graph: `README.md` (the model card: what it is, inputs and outputs, the training
config, the evaluation figures where there are some) and `config.yaml`.
"""

from __future__ import annotations

import copy
import json
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .agents import Agent
from .checkpoint import read_meta
from .config import dump_config
from .envs.wrappers import control_table
from .fileio import atomic_write_text
from .model_card import model_card
from .saved import load_agent

GRAPH_FORMATS = {"onnx": "policy.onnx", "torchscript": "policy.pt"}
ONNX_OPSET = 17


class PolicyGraph(nn.Module):
    """The policy network as one graph: observations in, controls (or Q values and their
    argmax) out; what `export_policy_graph` writes."""

    def __init__(self, net: nn.Module, discrete: bool) -> None:
        super().__init__()
        self.net, self.discrete = net, discrete

    def forward(self, obs: torch.Tensor):
        out = self.net(obs).float()  # (the encoder scales uint8 frames by 1/255 itself)
        if self.discrete:
            return out, out.argmax(dim=1)
        return out


def expert_observations(n: int, track_seed: int | str = 3) -> np.ndarray:
    """`(n, 4, 128, 128)` uint8: Race-v0's observations while the expert drives, from its
    reset on; real frames to check an exported graph against torch on."""
    from .controllers import sim_controller
    from .envs.race import RaceEnv

    env = RaceEnv(track_seed=track_seed)
    drive = sim_controller("expert", env)
    obs, _ = env.reset(seed=0)
    frames = [obs]
    while len(frames) < n:
        obs, _, terminated, truncated, _ = env.step(drive(obs))
        frames.append(env.reset()[0] if terminated or truncated else obs)
    env.close()
    return np.stack(frames)


def policy_graph(agent: Agent) -> PolicyGraph:
    """A float32 copy of the agent's policy network in evaluation mode: bf16 autocast, where
    the encoder was trained with it, is left out of the graph (not every runtime has it)."""
    net = copy.deepcopy(agent.policy_module()).float().eval()
    for module in net.modules():
        if getattr(module, "precision", None) == "bf16":
            module.precision = "fp32"
    return PolicyGraph(net, agent.discrete).eval()


def output_names(discrete: bool) -> list[str]:
    return ["q_values", "action"] if discrete else ["controls"]


def export_policy_graph(agent: Agent, obs_shape: tuple[int, ...], obs_dtype: torch.dtype,
                        path: Path, fmt: str) -> Path:
    """Write the agent's policy as `fmt` (`onnx` or `torchscript`) to `path`, batch size free."""
    graph = policy_graph(agent)
    example = torch.zeros((1, *obs_shape), dtype=obs_dtype)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")
    with torch.no_grad(), warnings.catch_warnings():
        # the TorchScript-based exporters warn that torch.export is the new way; they need no
        # extra package (torch.export's ONNX path needs onnxscript) and trace this graph fully
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", FutureWarning)
        # the networks' own input-shape checks: fixed by the example, as they should be
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        if fmt == "onnx":
            try:
                import onnx  # noqa: F401  (torch's exporter needs it)
            except ImportError as exc:
                raise ImportError("--format onnx needs the onnx package: pip install "
                                  "'pixeldrive[export]'") from exc
            names = output_names(agent.discrete)
            torch.onnx.export(graph, (example,), str(tmp), dynamo=False, input_names=["obs"],
                              output_names=names, opset_version=ONNX_OPSET,
                              dynamic_axes={n: {0: "batch"} for n in ["obs", *names]})
        elif fmt == "torchscript":
            torch.jit.save(torch.jit.trace(graph, example), str(tmp))
        else:
            raise ValueError(f"format must be one of {sorted(GRAPH_FORMATS)}, got {fmt!r}")
    tmp.replace(path)
    return path


def export_model(name_or_path: str, out: str | Path, fmt: str,
                 eval_file: str | Path | None = None) -> Path:
    """Export a checkpoint's (or run's, or `pretrained`'s) policy as `fmt` into `out` with its
    model card and config; returns the graph's path."""
    if fmt not in GRAPH_FORMATS:
        raise ValueError(f"--format must be one of {sorted(GRAPH_FORMATS)}, got {fmt!r}")
    cfg, agent, ckpt = load_agent(name_or_path)
    meta = read_meta(ckpt)
    obs_shape = tuple(meta["obs_shape"])
    pixels = cfg.env.obs_type == "pixels"
    out = Path(out)
    path = export_policy_graph(agent, obs_shape, torch.uint8 if pixels else torch.float32,
                               out / GRAPH_FORMATS[fmt], fmt)
    atomic_write_text(out / "config.yaml", dump_config(cfg))
    if agent.discrete:
        d = cfg.env.discrete
        rows = [f"{i},{s:g},{a:g},{b:g}"
                for i, (s, a, b) in enumerate(control_table(d.steer, d.accel, d.brake))]
        atomic_write_text(out / "action_table.csv", "\n".join(["index,steer,accel,brake", *rows])
                          + "\n")
    evaluation = find_evaluation(ckpt, eval_file)
    evaluations = [evaluation] if evaluation else []
    atomic_write_text(out / "README.md", model_card(cfg, meta, ckpt, obs_shape, pixels,
                                                    evaluations, name_or_path, graph=path))
    return path


def find_evaluation(ckpt: Path, eval_file: str | Path | None
                    ) -> tuple[str, dict[str, Any]] | None:
    """The evaluation to quote, with the file it came from: `eval_file`, else an eval.json
    beside the checkpoint (a shipped agent's), else the run's last evaluation (evals.jsonl of
    the run folder above it)."""
    if eval_file is not None:
        return Path(eval_file).name, json.loads(Path(eval_file).read_text())
    for folder in (ckpt.parent, ckpt.parent.parent):
        if (folder / "eval.json").is_file():
            return "eval.json", json.loads((folder / "eval.json").read_text())
        if (folder / "evals.jsonl").is_file():
            from .fileio import read_jsonl

            rows = read_jsonl(folder / "evals.jsonl")
            if rows:
                return "evals.jsonl", rows[-1]
    return None


def onnx_policy(path: str | Path, threads: int = 1) -> Callable[[np.ndarray], Any]:
    """An `act(obs)` that drives with an exported `policy.onnx` (`path`: the export folder or
    the file) through onnxruntime, for `pixeldrive.episodes.run_episodes` or `evaluate`: the
    controls (float32, 3) of a continuous policy, the action index (int) of a Q network —
    what `Agent.greedy()` returns for the same observation."""
    try:
        import onnxruntime as ort
    except ImportError as exc:
        raise ImportError("onnx_policy needs onnxruntime: pip install 'pixeldrive[export]'"
                          ) from exc
    path = Path(path)
    graph = path / GRAPH_FORMATS["onnx"] if path.is_dir() else path
    if not graph.is_file():
        raise FileNotFoundError(f"{graph} does not exist; write it with `pixeldrive export "
                                "CHECKPOINT --out DIR --format onnx`")
    options = ort.SessionOptions()
    options.intra_op_num_threads, options.inter_op_num_threads = threads, 1
    session = ort.InferenceSession(str(graph), options, providers=["CPUExecutionProvider"])
    outputs = {o.name for o in session.get_outputs()}
    discrete = "action" in outputs
    if not discrete and "controls" not in outputs:
        raise ValueError(f"{graph}: outputs {sorted(outputs)} are not a pixeldrive policy's "
                         "(`controls`, or `q_values` and `action`); export it again")
    dtype = np.uint8 if session.get_inputs()[0].type == "tensor(uint8)" else np.float32

    def act(obs: np.ndarray) -> Any:
        batch = np.asarray(obs, dtype=dtype)[None]
        if discrete:
            return int(session.run(["action"], {"obs": batch})[0][0])
        return session.run(["controls"], {"obs": batch})[0][0].astype(np.float32)

    return act
