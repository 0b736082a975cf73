"""The benchmark results in the tree are the ones the docs cite: every `benchmarks/results/...`
path named in README.md or docs/*.md exists, and every file in benchmarks/results is named
(by its path or, on docs/benchmarks.md, by its file name) somewhere in them."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results"
CITED_PATH = re.compile(r"benchmarks/results/([\w.\-]+\.(?:json|png))(?![\w\-])")
RESULT_NAME = re.compile(r"(?<![\w\-/.])([\w.\-]+\.(?:json|png))(?![\w\-])")


def docs() -> dict[str, str]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    return {str(p.relative_to(ROOT)): p.read_text(encoding="utf-8") for p in files}


def test_every_results_path_a_doc_names_exists() -> None:
    missing = sorted({f"{doc}: benchmarks/results/{name}" for doc, text in docs().items()
                      for name in CITED_PATH.findall(text) if not (RESULTS / name).is_file()})
    assert not missing, "docs cite results that are not in benchmarks/results:\n" + \
        "\n".join(missing)


def test_every_file_named_on_the_benchmarks_page_exists() -> None:
    # the page names its results by file name (`sim_throughput.json`); eval.json and
    # eval-mirrored.json are the shipped agents' files in models/pretrained
    text = (ROOT / "docs" / "benchmarks.md").read_text(encoding="utf-8")
    shipped = {p.name for p in (ROOT / "models" / "pretrained").rglob("*.json")}
    missing = sorted(n for n in set(RESULT_NAME.findall(text))
                     if not (RESULTS / n).is_file() and n not in shipped)
    assert not missing, f"docs/benchmarks.md names results that do not exist: {missing}"


def test_every_results_file_is_cited() -> None:
    texts = docs()
    named = {name for text in texts.values() for name in CITED_PATH.findall(text)}
    named |= set(RESULT_NAME.findall(texts["docs/benchmarks.md"]))
    files = sorted(p.name for p in RESULTS.iterdir() if p.is_file())
    assert files, "benchmarks/results is empty"
    uncited = [n for n in files if n not in named]
    assert not uncited, "results no doc cites (cite them in docs/benchmarks.md or git rm " \
        f"them): {uncited}"
