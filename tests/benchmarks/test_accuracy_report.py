"""The accuracy benchmark's report is what its script renders from the recorded results,
and every record says which committed code produced it."""

import json

import pytest

from tests.benchmarks.helpers import BENCHMARKS, load_script

FOLDER = BENCHMARKS / "accuracy"


@pytest.fixture(scope="module")
def benchmark():
    return load_script("accuracy")


@pytest.fixture(scope="module")
def results():
    return json.loads((FOLDER / "results.json").read_text())


def test_results_md_is_rendered_from_results_json(benchmark, results):
    # Fails when records were merged without ``run.py --report-only`` (or the md was edited).
    assert benchmark.render(results) == (FOLDER / "results.md").read_text()


def test_every_record_comes_from_a_recorded_clean_run(results):
    runs = {run["revision"] for run in results["runs"]}
    assert all(not revision.endswith("-dirty") for revision in runs)
    assert {record["revision"] for record in results["records"]} <= runs


def test_records_are_filed_under_known_variants_and_models(benchmark, results):
    for record in results["records"]:
        assert record["model"] in benchmark.MODELS
        assert record["variant"] in benchmark.VARIANTS or record["variant"].startswith(
            "classic-w"), record["variant"]


def test_targets_mark_a_missed_target(benchmark):
    # Two seeds of one dataset: replay 0.10 under the forest, so its gap carries the mark.
    records = [{"dataset": "opencap", "variant": variant, "model": model, "stream": "s",
                "seed": seed, "task": task, "r2": r2, "train_seconds": 1.0}
               for seed in (0, 1)
               for task in benchmark.BENCHMARKS["opencap"].tasks
               for variant, model, r2 in (("classic-w32", "forest", 0.9),
                                          ("new", "replay", 0.8 + 0.001 * seed))]
    lines = benchmark.targets(benchmark.summarise(records), records)
    replay = next(line for line in lines if line.startswith("| opencap | replay |"))
    forest = next(line for line in lines if line.startswith("| opencap | forest |"))
    assert "-0.100 ✗" in replay and "✗" not in forest
    assert next(line for line in lines if line.startswith("| opencap | pnn |")).count("–") == 6


def test_a_run_split_by_seed_says_which_seeds_it_ran(benchmark):
    # --first-seed runs are named by their seeds, so the header says what each run holds.
    assert benchmark._seed_text({"seeds": 5}) == "5 seeds"
    assert benchmark._seed_text({"seeds": 1, "first_seed": 0}) == "seed 0"
    assert benchmark._seed_text({"seeds": 1, "first_seed": 3}) == "seed 3"
    assert benchmark._seed_text({"seeds": 2, "first_seed": 3}) == "seeds 3-4"


def test_the_header_lists_only_runs_that_some_record_comes_from(benchmark):
    def run(revision, seeds, first=0, date="d"):
        return {"revision": revision, "datasets": "opencap", "variants": "new",
                "seeds": seeds, "first_seed": first, "date": date}

    def record(revision, seed):
        return {"revision": revision, "dataset": "opencap", "variant": "new", "seed": seed}

    replaced, rerun, other = run("aaa", 2), run("aaa", 2), run("bbb", 1, first=2)
    kept_partly = run("ccc", 3)
    results = {"runs": [kept_partly, replaced, rerun, other],
               "records": [record("aaa", 0), record("aaa", 1), record("bbb", 2),
                           record("ccc", 2)]}
    # The rerun of the same revision and seeds replaced the first run's records.
    described = benchmark.runs_with_records(results)
    assert [r is x for r, x in zip(described, [kept_partly, rerun, other])] == [True] * 3
    assert len(described) == 3
