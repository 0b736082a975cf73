"""Fuzzed inputs from outside (configs, game profiles, `--set` values, meta.json, dataset
manifests, command lines) end in acceptance or one clean error naming what it rejects; never
a traceback. The cases are `benchmarks/fuzz_cases.py`'s, a few of each here (seconds in all);
`benchmarks/fuzz.py` runs thousands."""

from __future__ import annotations

import importlib.util
import random
import sys
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

CASES = Path(__file__).resolve().parents[2] / "benchmarks" / "fuzz_cases.py"


def _load_cases():
    spec = importlib.util.spec_from_file_location("fuzz_cases", CASES)
    module = importlib.util.module_from_spec(spec)
    sys.modules["fuzz_cases"] = module
    spec.loader.exec_module(module)
    return module


fuzz_cases = _load_cases()


@pytest.mark.parametrize("target", sorted(fuzz_cases.TARGETS))
def test_fuzzed_inputs_end_in_acceptance_or_a_named_error(target: str, tmp_path_factory) -> None:
    case = fuzz_cases.TARGETS[target]
    tmp = tmp_path_factory.mktemp(target.replace(".", "_"))
    seen: list[str] = []

    @settings(max_examples=10, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(seed=st.integers(0, 2**32 - 1))
    def run(seed: int) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            outcome = case(random.Random(seed), tmp)
        seen.append(outcome)
        assert outcome in (fuzz_cases.Outcome.ACCEPTED, fuzz_cases.Outcome.CLEAN), \
            f"{target} case with seed {seed}: {outcome}"

    run()
    assert fuzz_cases.Outcome.CLEAN in seen  # the mutations do reach the checks


@pytest.mark.parametrize(("text", "field"), [
    ("a: " + "[" * 5000 + "]" * 5000, "(syntax)"),
    ("a:\n" + "".join(" " * i + "b:\n" for i in range(1, 3000)), "(syntax)"),
])
def test_a_config_nested_thousands_deep_is_one_error_naming_the_file(tmp_path: Path, text,
                                                                     field) -> None:
    from pixeldrive.config import ConfigError, load_config
    from pixeldrive.games import load_profile

    path = tmp_path / "deep.yaml"
    path.write_text(text)
    for load in (load_config, load_profile):
        with pytest.raises(ConfigError) as info:
            load(path)
        assert info.value.field == field and str(path) in str(info.value)
        assert "recursion" not in str(info.value)


def test_a_binary_profile_names_the_file(tmp_path: Path) -> None:
    from pixeldrive.config import ConfigError
    from pixeldrive.games import load_profile

    path = tmp_path / "game.yaml"
    path.write_bytes(bytes(range(128, 256)) * 3)
    with pytest.raises(ConfigError, match="UTF-8") as info:
        load_profile(path)
    assert str(path) in str(info.value)
