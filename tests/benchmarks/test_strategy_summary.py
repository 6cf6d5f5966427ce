"""The strategy benchmark's summary is generated from its recorded results, and is current.

Every recorded run sits where ``rerun_all.sh`` writes it (``<setting>/seed<N>/`` or
``timing/<what>/round<N>/``), came from a committed tree, and has a command that reruns it.
"""

import json
import re

from tests.benchmarks.helpers import BENCHMARKS, load_script

ROOT = BENCHMARKS / "strategies"
AVALANCHE = BENCHMARKS / "strategies_avalanche"
RERUN = ROOT / "rerun_all.sh"


def load_benchmark():
    return load_script("strategies")


def recorded_runs():
    """(path, json) of every recorded run behind the summary."""
    paths = sorted(ROOT.glob("**/results.json")) + sorted(AVALANCHE.glob("**/results.json"))
    return [(path, json.loads(path.read_text())) for path in paths]


def test_summary_md_is_what_run_py_summary_renders_from_the_recorded_results():
    # Fails when a run was recorded without regenerating summary.md (or summary.md edited).
    assert load_benchmark().render_summary() == (ROOT / "summary.md").read_text()


def test_readme_tables_are_copies_of_the_generated_ones():
    summary = (ROOT / "summary.md").read_text()
    readme = (ROOT / "README.md").read_text()
    for header in ("| strategy | seed 0 |", "|  | round 1 | round 2 |"):
        start = summary.index(header)
        block = summary[start:summary.index("\n\n", start)]
        assert block in readme, header


def test_every_recorded_accuracy_run_comes_from_a_committed_tree():
    runs = recorded_runs()
    assert len(runs) >= 20
    for path, run in runs:
        if "strategies" in run:  # benchmarks/strategies/run.py records its revision
            revision = run["machine"]["revision"]
        else:  # the Avalanche script records one since it moved; older runs have none
            revision = run["machine"].get("revision", "")
        assert not revision.endswith("-dirty"), path


def test_runs_are_laid_out_by_setting_and_seed_or_by_round():
    for path, run in recorded_runs():
        base = ROOT if ROOT in path.parents else AVALANCHE
        parts = path.relative_to(base).parts
        assert (path.parent / "results.md").is_file(), path
        if parts[0] == "timing":
            assert len(parts) == 4 and re.fullmatch(r"round[1-9]\d*", parts[2]), path
        else:
            assert len(parts) == 3 and re.fullmatch(r"seed\d+", parts[1]), path
            assert run["setup"]["seed"] == int(parts[1][4:]), path
    # Nothing else is recorded: no json or md outside that layout.
    for base in (ROOT, AVALANCHE):
        for path in [*base.glob("**/*.json"), *base.glob("**/*.md")]:
            assert path.name in {"results.json", "results.md", "README.md", "summary.md"}, path
            if path.name in {"README.md", "summary.md"}:
                assert path.parent == base, path


def test_every_recorded_run_has_its_command_in_rerun_all():
    script = RERUN.read_text()
    for path, _ in recorded_runs():
        if ROOT in path.parents:
            prefix, parts = "$B", path.parent.relative_to(ROOT).parts
        else:
            prefix, parts = "$AV", path.parent.relative_to(AVALANCHE).parts
        folder, last = "/".join(parts[:-1]), parts[-1]
        kind, number = re.fullmatch(r"(seed|round)(\d+)", last).groups()
        pattern = re.escape(f"--out {prefix}/{folder}/{kind}") + rf"({number}\b|\${kind}\b)"
        assert re.search(pattern, script), path


def test_timing_rounds_are_what_rerun_all_records_by_default():
    rounds = int(re.search(r"ROUNDS:-(\d+)", RERUN.read_text()).group(1))
    for what in ("ours", "ours_ewc", "avalanche"):
        found = sorted(p.name for p in (ROOT / "timing" / what).iterdir())
        assert found == [f"round{i}" for i in range(1, rounds + 1)], what
