"""Turn a mapping into a typed pydantic model with one error that names the source, the
field and the reason: the shared checking behind training configs and game profiles."""

from __future__ import annotations

import re
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError


class ConfigError(ValueError):
    """A config that cannot run: names the source, the field and the reason."""

    def __init__(self, source: str, field: str, reason: str) -> None:
        self.source, self.field, self.reason = source, field, reason
        super().__init__(f"{source}: field `{field}`: {reason}")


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
    try:
        return model.model_validate(data)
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
