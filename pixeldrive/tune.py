"""Hyperparameter search on Optuna (`pip install 'pixeldrive[tune]'`), as the seed paper's
NNI search: a search-space YAML beside a preset, each trial one training run, the objective
how fast it reaches the preset's goal.

    TUNE_DIR/
        study.db        the Optuna study in SQLite: resumes after a kill, shared by every
                        `pixeldrive tune` process pointed at the same folder
        trials/NNNN/    each trial's run folder (train.py's layout)
        best.yaml       the preset with the best trial's parameters (written atomically)
        best.json       its value, parameters and trial number
        study.png       values per trial, pruned ones marked, the best so far (matplotlib)

Objectives: `episodes` / `steps` to convergence (the preset's `target_score` over its
`target_window`; minimised; a run that never gets there scores its budget times
1 + shortfall/|goal|, so it always ranks behind one that does), or `eval_return` (the mean
return of the final held-out evaluation, maximised). After every `report_every` episodes a
trial reports its shortfall (goal − mean of the last window; `eval_return`: that mean
return) and the pruner stops a trial that is behind the others at the same episode.

A trial killed with its process (kill -9) stays RUNNING in the database until its heartbeat
is `grace_s` old; the next trial any process starts then marks it failed and queues its
parameters again.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .config import TrainConfig, apply_overrides, dump_config, load_config, preset_path
from .fileio import atomic_write_text
from .validation import ConfigError, read_yaml, set_dotted, validate_model

Objective = Literal["episodes", "steps", "eval_return"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ParamSpace(_Strict):
    """One searched field: `float: [low, high]` or `int: [low, high]` (`log: true` for a log
    scale), or `choice: [...]`."""
    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    float_range: tuple[float, float] | None = Field(None, alias="float")
    int_range: tuple[int, int] | None = Field(None, alias="int")
    choice: list[Any] | None = None
    log: bool = False

    @model_validator(mode="after")
    def _one_kind(self) -> ParamSpace:
        kinds = [k for k in ("float_range", "int_range", "choice") if getattr(self, k) is not None]
        if len(kinds) != 1:
            raise ValueError("give exactly one of float: [low, high], int: [low, high] or "
                             "choice: [...]")
        rng = self.float_range or self.int_range
        if rng is not None and not rng[0] < rng[1]:
            raise ValueError(f"{kinds[0].split('_')[0]}: low {rng[0]} must be below high "
                             f"{rng[1]}")
        if self.log and (rng is None or rng[0] <= 0):
            raise ValueError("log: a log scale needs a numeric range above 0")
        if self.choice is not None and not self.choice:
            raise ValueError("choice: needs at least one value")
        return self


class PrunerConfig(_Strict):
    kind: Literal["median", "none"] = "median"
    startup_trials: int = Field(3, ge=0)  # trials that run to the end before any is pruned
    warmup_reports: int = Field(2, ge=0)  # reports of a trial before it may be pruned


class SearchSpace(_Strict):
    preset: str  # a preset name (seeds/lunar-ddpg) or a YAML path, relative to this file
    objective: Objective = "episodes"
    trials: int = Field(20, ge=1)  # finished (complete or pruned) trials the study runs to
    overrides: dict[str, Any] = Field(default_factory=dict)  # every trial: e.g. a budget
    params: dict[str, ParamSpace]
    report_every: int = Field(10, ge=1)  # episodes between intermediate values
    pruner: PrunerConfig = Field(default_factory=PrunerConfig)
    sampler_seed: int | None = 0
    heartbeat_s: int = Field(10, ge=1)
    grace_s: int = Field(30, ge=2)

    @model_validator(mode="after")
    def _consistent(self) -> SearchSpace:
        if not self.params:
            raise ValueError("params: name at least one field to search")
        if self.grace_s <= self.heartbeat_s:
            raise ValueError("grace_s: must be longer than heartbeat_s")
        return self

    @property
    def direction(self) -> str:
        return "maximize" if self.objective == "eval_return" else "minimize"


def load_search_space(path: str | Path) -> tuple[SearchSpace, TrainConfig, dict[str, Any]]:
    """The search space, its base config and the base config's raw mapping; every trial's
    parameters are checked against the config before any trial runs."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(str(path), "(file)", "no such file")
    space = validate_model(SearchSpace, read_yaml(path), str(path),
                           "see pixeldrive/tune.py for the fields a search space has")
    base_path = path.parent / space.preset
    if not base_path.exists() and not space.preset.endswith((".yaml", ".yml")):
        base_path = preset_path(space.preset)
    base = load_config(base_path, space.overrides)  # the preset itself must validate
    data = read_yaml(base_path) or {}
    for key, value in space.overrides.items():
        set_dotted(data, key, value)
    objective_needs(space, base, str(path))
    for key, p in space.params.items():  # the ends of each range must make a valid config
        for value in (p.choice if p.choice is not None else (p.float_range or p.int_range)):
            try:
                apply_overrides(_copy(data), str(base_path), {key: value})
            except ConfigError as exc:
                raise ConfigError(str(path), f"params.{key}", f"{value!r} gives no valid "
                                  f"config: {exc.reason} ({exc.field})") from None
    return space, base, data


def objective_needs(space: SearchSpace, base: TrainConfig, source: str) -> None:
    if space.objective != "eval_return" and base.target_score is None:
        raise ConfigError(source, "objective", f"{space.objective} to the goal needs the "
                          "preset's target_score (set it under overrides)")
    if space.objective == "eval_return" and not base.evaluation_samples:
        raise ConfigError(source, "objective", "eval_return needs evaluation_samples > 0")


def _copy(data: dict[str, Any]) -> dict[str, Any]:
    return yaml.safe_load(yaml.safe_dump(data))


def suggest(trial: Any, space: SearchSpace) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for key, p in space.params.items():
        if p.float_range is not None:
            values[key] = trial.suggest_float(key, *p.float_range, log=p.log)
        elif p.int_range is not None:
            values[key] = trial.suggest_int(key, *p.int_range, log=p.log)
        else:  # choices by index: Optuna stores only scalars, the list may hold lists
            index = trial.suggest_categorical(key, list(range(len(p.choice or []))))
            values[key] = (p.choice or [])[index]
    return values


def score(result: dict[str, Any], cfg: TrainConfig, objective: Objective,
          best_window_mean: float) -> float:
    """A finished run's objective value (see the module docstring)."""
    if objective == "eval_return":
        return float((result.get("last_eval") or {}).get("mean_return", -math.inf))
    key = "episodes" if objective == "episodes" else "steps"
    if result.get("converged"):
        return float(result["converged"][key])
    goal = float(cfg.target_score or 0.0)
    shortfall = max(goal - best_window_mean, 0.0) if math.isfinite(best_window_mean) else abs(goal)
    limit = cfg.num_episodes if key == "episodes" else cfg.total_steps
    return float(limit) * (1.0 + shortfall / max(abs(goal), 1.0))


def optuna_module():
    try:
        import optuna
    except ImportError:
        raise ImportError("pixeldrive tune needs Optuna: pip install 'pixeldrive[tune]' (or pip "
                          "install optuna)") from None
    return optuna


def open_study(space: SearchSpace, tune_dir: Path):
    optuna = optuna_module()
    from optuna.storages import RDBStorage, RetryFailedTrialCallback

    tune_dir.mkdir(parents=True, exist_ok=True)
    storage = RDBStorage(
        f"sqlite:///{tune_dir.resolve() / 'study.db'}",
        engine_kwargs={"connect_args": {"timeout": 60}},  # processes wait for the lock
        heartbeat_interval=space.heartbeat_s, grace_period=space.grace_s,
        failed_trial_callback=RetryFailedTrialCallback(max_retry=3))
    pruner = (optuna.pruners.NopPruner() if space.pruner.kind == "none" else
              optuna.pruners.MedianPruner(n_startup_trials=space.pruner.startup_trials,
                                          n_warmup_steps=space.pruner.warmup_reports))
    sampler = optuna.samplers.TPESampler(seed=space.sampler_seed)
    return optuna.create_study(study_name="pixeldrive", storage=storage, sampler=sampler,
                               pruner=pruner, direction=space.direction, load_if_exists=True)


def finished_trials(study) -> list:
    from optuna.trial import TrialState

    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))


def run_study(space_path: str | Path, tune_dir: str | Path,
              on_trial: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Run trials until the study (in `tune_dir`, new or resumed) has `trials` finished ones;
    returns the best trial's summary."""
    optuna = optuna_module()
    from .train import Trainer

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space, base, data = load_search_space(space_path)
    tune_dir = Path(tune_dir)
    study = open_study(space, tune_dir)

    def objective(trial) -> float:
        values = suggest(trial, space)
        cfg = apply_overrides(_copy(data), f"trial {trial.number}", values)
        run_dir = tune_dir / "trials" / f"{trial.number:04d}"
        best = {"mean": -math.inf}  # the best window mean so far (full windows only)

        def progress(row: dict[str, Any]) -> None:
            if row.get("kind") != "episode":
                return
            episodes, window = row["episode"] + 1, row["mean_window"]
            if episodes >= cfg.target_window:
                best["mean"] = max(best["mean"], window)
            if episodes % space.report_every:
                return
            value = (window if space.objective == "eval_return"
                     else float(cfg.target_score or 0.0) - window)
            trial.report(value, step=episodes)
            if trial.should_prune():
                raise optuna.TrialPruned(f"behind the others at episode {episodes}")

        result = Trainer(cfg, run_dir, progress=progress, report=False).train()
        value = score(result, cfg, space.objective, best["mean"])
        trial.set_user_attr("converged", result.get("converged"))
        trial.set_user_attr("wall_time", result["wall_time"])
        return value

    def after(study, trial) -> None:
        write_best(study, space, data, tune_dir)
        if on_trial:
            on_trial({"number": trial.number, "state": trial.state.name, "value": trial.value,
                      "params": trial.params, "finished": len(finished_trials(study)),
                      "trials": space.trials})

    while len(finished_trials(study)) < space.trials:
        study.optimize(objective, n_trials=1, callbacks=[after], catch=())
    write_best(study, space, data, tune_dir)
    return best_summary(study, space)


def decode_params(space: SearchSpace, params: dict[str, Any]) -> dict[str, Any]:
    """Optuna's stored parameters → config values (choices are stored by index)."""
    return {k: (space.params[k].choice[v] if space.params[k].choice is not None else v)
            for k, v in params.items() if k in space.params}


def best_summary(study, space: SearchSpace) -> dict[str, Any]:
    complete = [t for t in study.get_trials(deepcopy=False) if t.value is not None
                and t.state.name == "COMPLETE"]
    if not complete:
        return {"best": None, "finished": len(finished_trials(study))}
    best = study.best_trial
    return {"best": {"number": best.number, "value": best.value,
                     "params": decode_params(space, best.params),
                     "converged": best.user_attrs.get("converged")},
            "objective": space.objective, "direction": space.direction,
            "finished": len(finished_trials(study)), "complete": len(complete)}


def write_best(study, space: SearchSpace, data: dict[str, Any], tune_dir: Path) -> None:
    """best.yaml (the preset with the best parameters) and best.json, each renamed into place
    so that a reader (or another process) never sees half a file."""
    summary = best_summary(study, space)
    if summary["best"] is None:
        return
    cfg = apply_overrides(_copy(data), "best trial", summary["best"]["params"])
    header = (f"# best of {summary['complete']} complete trials ({space.objective}: "
              f"{summary['best']['value']:g}, trial {summary['best']['number']})\n")
    atomic_write_text(tune_dir / "best.yaml", header + dump_config(cfg))
    atomic_write_text(tune_dir / "best.json", json.dumps(summary, indent=2))


def plot_study(tune_dir: str | Path, space_path: str | Path) -> Path:
    """study.png: each finished trial's value (pruned ones at their last report), the best so
    far as a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    space = validate_model(SearchSpace, read_yaml(Path(space_path)), str(space_path), "")
    tune_dir = Path(tune_dir)
    study = open_study(space, tune_dir)
    fig, ax = plt.subplots(figsize=(7, 4))
    best, best_line, pruned = None, [], []
    better = max if space.direction == "maximize" else min
    for t in finished_trials(study):
        if t.state.name == "COMPLETE":
            ax.scatter(t.number, t.value, color="tab:blue", s=18)
            best = t.value if best is None else better(best, t.value)
            best_line.append((t.number, best))
        else:
            pruned.append(t.number)
    if best_line:
        ax.step(*zip(*best_line, strict=True), where="post", color="tab:orange", label="best")
        ax.legend()
    for number in pruned:  # their values are intermediate, in other units: a tick each
        ax.axvline(number, color="tab:gray", alpha=0.3, lw=1)
    ax.set_xlabel("trial (grey lines: pruned)")
    ax.set_ylabel(space.objective)
    ax.set_title(f"{len(best_line)} complete, {len(pruned)} pruned")
    out = tune_dir / "study.png"
    tmp = out.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    tmp.replace(out)
    return out
