"""The task-free benchmark replaces a dataset's records only with all of its cells, and
its header describes exactly the runs whose records are left."""

from tests.benchmarks.helpers import load_script


def _records(revision, dataset, seeds=2, recognizer="summary"):
    return [{"revision": revision, "dataset": dataset, "stream": dataset, "seed": s,
             "recognizer": recognizer} for s in range(seeds)]


def _run(revision, datasets, recognizer="summary"):
    return {"revision": revision, "recognizer": recognizer, "datasets": datasets}


def _old_results():
    return {"records": (_records("aaa", "cmu") + _records("aaa", "epic5")
                        + _records("bbb", "hamner") + _records("ccc", "cmu", 1, "features")),
            "runs": [_run("aaa", "cmu,epic5"), _run("bbb", "hamner"),
                     _run("ccc", "cmu", "features")]}


def test_a_finished_dataset_replaces_only_its_own_records():
    script = load_script("task_free")
    results = _old_results()
    run = _run("new", "epic5")
    script.merge_dataset(results, _records("new", "epic5"), run)
    kept = {(r["revision"], r["dataset"], r["recognizer"]) for r in results["records"]}
    assert kept == {("aaa", "cmu", "summary"), ("new", "epic5", "summary"),
                    ("bbb", "hamner", "summary"), ("ccc", "cmu", "features")}
    # The earlier run keeps the dataset it still has records of; this run is described.
    assert [(r["revision"], r["datasets"]) for r in results["runs"]] == [
        ("aaa", "cmu"), ("bbb", "hamner"), ("ccc", "cmu"), ("new", "epic5")]


def test_a_run_whose_records_are_all_replaced_goes_and_this_run_is_listed_once():
    script = load_script("task_free")
    results = _old_results()
    run = _run("new", "hamner")
    script.merge_dataset(results, _records("new", "hamner"), run)
    run["datasets"] = "hamner,cmu"
    script.merge_dataset(results, _records("new", "cmu"), run)
    assert [(r["revision"], r["datasets"]) for r in results["runs"]] == [
        ("aaa", "epic5"), ("ccc", "cmu"), ("new", "hamner,cmu")]
    assert sum(r is run for r in results["runs"]) == 1
    assert len(results["records"]) == 2 + 2 + 2 + 1


def test_a_rerun_at_the_same_revision_replaces_the_runs_entry():
    script = load_script("task_free")
    results = {"records": _records("same", "cmu") + _records("same", "epic5"),
               "runs": [_run("same", "cmu,epic5")]}
    run = _run("same", "cmu")
    script.merge_dataset(results, _records("same", "cmu", seeds=3), run)
    assert [(r["revision"], r["datasets"]) for r in results["runs"]] == [
        ("same", "epic5"), ("same", "cmu")]
    assert sum(r["dataset"] == "cmu" for r in results["records"]) == 3
