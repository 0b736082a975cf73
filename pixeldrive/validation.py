"""Turn a mapping into a typed pydantic model with one error that names the source, the
field and the reason: the shared checking behind training configs and game profiles."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

MAX_DEPTH = 64  # nesting no config or profile needs; deeper is refused before it is walked


class ConfigError(ValueError):
    """A config that cannot run: names the source, the field and the reason."""

    def __init__(self, source: str, field: str, reason: str) -> None:
        self.source, self.field, self.reason = source, field, reason
        # "(file)", "(syntax)", "(name)", "(top level)": the whole thing, not a field of it
        where = "" if field.startswith("(") else f"field `{field}`: "
        super().__init__(f"{source}: {where}{reason}")


def nesting_depth(data: Any, limit: int = MAX_DEPTH) -> int:
    """How deeply lists and mappings nest in `data`, counted up to `limit` + 1 without
    recursion (a hostile file may nest thousands of levels)."""
    deepest, todo = 0, [(data, 1)]
    while todo:
        value, depth = todo.pop()
        if isinstance(value, dict | list | tuple):
            deepest = max(deepest, depth)
            if depth > limit:
                return depth
            children = value.values() if isinstance(value, dict) else value
            todo.extend((child, depth + 1) for child in children)
    return deepest


def read_yaml(path: Path) -> Any:
    """The YAML document of a config or profile file; every way it can be unreadable is a
    `ConfigError` naming the file."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(source, "(file)", f"not UTF-8 text (byte {exc.start}: {exc.reason}); "
                          "a config or profile is a YAML text file") from None
    except OSError as exc:
        raise ConfigError(source, "(file)", f"cannot read it: {exc.strerror or exc}") from None
    # a flow collection nested thousands deep exhausts the parser's recursion: refused first
    if max(text.count("["), text.count("{")) > MAX_DEPTH and _flow_depth(text) > MAX_DEPTH:
        raise ConfigError(source, "(syntax)", f"nested more than {MAX_DEPTH} levels deep; no "
                          "config or profile needs that")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(source, "(syntax)", f"not valid YAML: {yaml_problem(exc)}") from None
    except RecursionError:
        raise ConfigError(source, "(syntax)", f"nested too deeply; no config or profile needs "
                          f"more than {MAX_DEPTH} levels") from None
    return data


def _flow_depth(text: str) -> int:
    depth = deepest = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
    return deepest


def yaml_problem(exc: yaml.YAMLError) -> str:
    """What a YAML parser objects to, and where, in one line."""
    problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
    mark = getattr(exc, "problem_mark", None)
    return f"{problem} at line {mark.line + 1}, column {mark.column + 1}" if mark else problem


_UNION_TAGS = {"int", "float", "str", "bool", "list[int]", "tuple[float,float,float]",
               "DiscreteConfig", "NetworkConfig", "OptimizerConfig", "DemonstrationConfig",
               "none", "None"}


def _format_loc(loc: tuple) -> str:
    """`env.track_seeds`, not pydantic's `env.track_seeds.int` (its union member tags)."""
    parts = [str(p) for p in loc if not str(p).startswith("function-")]
    while len(parts) > 1 and (parts[-1] in _UNION_TAGS or "[" in parts[-1]):
        parts.pop()
    return ".".join(parts) or "(top level)"


M = TypeVar("M", bound=BaseModel)


def validate_model(model: type[M], data: Any, source: str, fields_hint: str) -> M:
    """Validate a mapping into `model`, raising `ConfigError` (source, field, reason) on the
    first problem; `fields_hint` says where the valid fields are listed."""
    if not isinstance(data, dict):
        raise ConfigError(source, "(top level)", f"expected a mapping of fields, got "
                          f"{type(data).__name__}")
    if nesting_depth(data) > MAX_DEPTH:
        raise ConfigError(source, "(top level)", f"nested more than {MAX_DEPTH} levels deep; "
                          "no config or profile needs that")
    try:
        return model.model_validate(data)
    except RecursionError:
        raise ConfigError(source, "(top level)", "nested too deeply to check") from None
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = _format_loc(tuple(err.get("loc", ())))
        msg = str(err.get("msg", "invalid"))
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
            # model-level checks name their own field before a colon
            named = re.match(r"([a-z_][a-z0-9_.]*): (.*)", msg, re.S)
            if named:
                field = named.group(1)
                loc = field if loc == "(top level)" else f"{loc}.{field}"
                msg = named.group(2)
        if err.get("type") == "extra_forbidden":
            msg = f"unknown field (a typo? {fields_hint})"
        raise ConfigError(source, loc, msg) from None


def set_dotted(data: dict, dotted: str, value: Any) -> None:
    """`set_dotted(d, "replay_memory.memory_size", 5000)`: create sections as needed."""
    keys = dotted.split(".")
    cur = data
    for k in keys[:-1]:
        nxt = cur.get(k)
        if not isinstance(nxt, dict):
            nxt = {}
            cur[k] = nxt
        cur = nxt
    cur[keys[-1]] = value
