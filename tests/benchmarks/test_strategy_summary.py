"""The strategy benchmark's summary is generated from its recorded results, and is current."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2] / "benchmarks" / "strategies"


def load_summary():
    spec = importlib.util.spec_from_file_location("strategy_summary", ROOT / "summary.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_summary_md_is_what_summary_py_renders_from_the_recorded_results():
    # Fails when a run was recorded without regenerating summary.md (or summary.md edited).
    assert load_summary().render() == (ROOT / "summary.md").read_text()


def test_readme_tables_are_copies_of_the_generated_ones():
    summary = (ROOT / "summary.md").read_text()
    readme = (ROOT / "README.md").read_text()
    for header in ("| strategy | seed 0 |", "|  | round 1 | round 2 |"):
        start = summary.index(header)
        block = summary[start:summary.index("\n\n", start)]
        assert block in readme, header


def test_every_recorded_accuracy_run_comes_from_a_committed_tree():
    runs = sorted(ROOT.glob("**/results.json"))
    assert len(runs) >= 10
    for path in runs:
        revision = json.loads(path.read_text())["machine"]["revision"]
        assert not revision.endswith("-dirty"), path
