"""The documentation covers the public API, the benchmarks and the gallery it promises.

These tests read the documentation's sources only (no Sphinx build), so they run with
the rest of the suite: a new public object, benchmark result or example that the docs
do not list fails here, with the file to edit in the message.
"""

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
API = DOCS / "api.rst"
EXAMPLES = ROOT / "examples"

#: The public modules whose ``__all__`` the API reference documents.
PUBLIC_MODULES = [
    "skprospective",
    "skprospective.strategies",
    "skprospective.preprocessing",
    "skprospective.nn",
    "skprospective.rehearsal",
    "skprospective.simulation",
    "skprospective.metrics",
    "skprospective.evaluation",
    "skprospective.datasets",
    "skprospective.deploy",
    "skprospective.cli",
]


def autosummary_entries(text):
    """``{module: [names]}`` of every autosummary block, by its ``currentmodule``."""
    entries, module, in_block = {}, None, False
    for line in text.splitlines():
        if match := re.match(r"\.\. currentmodule:: (\S+)", line):
            module = match[1]
            in_block = False
        elif line.startswith(".. autosummary::"):
            in_block = True
        elif in_block:
            stripped = line.strip()
            if not stripped or stripped.startswith(":"):
                continue
            if not line.startswith(" "):
                in_block = False
                continue
            entries.setdefault(module, []).append(stripped.lstrip("~"))
    return entries


def test_the_parser_reads_autosummary_blocks():
    text = (".. currentmodule:: pkg\n\n.. autosummary::\n   :toctree: generated/\n\n"
            "   A\n   b\n\nProse.\n\n.. currentmodule:: pkg.sub\n\n.. autosummary::\n\n"
            "   C\n")
    assert autosummary_entries(text) == {"pkg": ["A", "b"], "pkg.sub": ["C"]}


@pytest.mark.parametrize("module", PUBLIC_MODULES)
def test_every_public_name_is_in_the_api_reference(module):
    names = importlib.import_module(module).__all__
    listed = autosummary_entries(API.read_text(encoding="utf-8")).get(module, [])
    missing = sorted(set(names) - set(listed))
    assert not missing, (f"{module}.__all__ has {missing}, not listed in docs/api.rst: add "
                         f"each to an autosummary block under '.. currentmodule:: {module}'")
    stale = sorted(set(listed) - set(names))
    assert not stale, f"docs/api.rst lists {stale} under {module}, not in its __all__"


def test_the_api_reference_documents_only_public_modules():
    assert set(autosummary_entries(API.read_text(encoding="utf-8"))) == set(PUBLIC_MODULES)


def test_every_benchmark_result_is_on_the_benchmarks_page():
    page = (DOCS / "benchmarks.md").read_text(encoding="utf-8")
    included = set(re.findall(r"```\{include\} \.\./benchmarks/(\S+)", page))
    results = {p.relative_to(ROOT / "benchmarks").as_posix()
               for p in (ROOT / "benchmarks").glob("*/results.md")}
    results.add("README.md")
    missing = sorted(results - included)
    assert not missing, f"benchmark files not included in docs/benchmarks.md: {missing}"


def _examples():
    return sorted(EXAMPLES.glob("*/plot_*.py"))


def test_the_gallery_has_sections_and_enough_examples():
    assert (EXAMPLES / "README.txt").is_file()
    assert len(_examples()) >= 12
    assert not list(EXAMPLES.glob("plot_*.py")), "examples belong in a section folder"
    for section in {path.parent for path in _examples()}:
        assert (section / "README.txt").is_file(), f"{section} needs a README.txt"


@pytest.mark.parametrize("path", _examples(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_examples_follow_the_gallery_rules(path):
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    docstring = ast.get_docstring(tree)
    assert docstring and re.match(r".+\n=+\n", docstring), "a title, underlined with ="
    assert "set_num_threads" not in source, "examples keep the estimators' thread policy"
    assert "# %%" in source, "text cells say what each figure shows"
    assert re.search(r"set_[xy]label\(|plot_(task_matrix|stage_curves)\(", source), (
        "label the axes (with units)")
