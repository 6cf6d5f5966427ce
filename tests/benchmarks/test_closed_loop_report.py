"""The closed-loop benchmark keeps one run per configuration, and its report is what its
script renders from the recorded runs."""

import json

import pytest

from tests.benchmarks.helpers import BENCHMARKS, load_script

FOLDER = BENCHMARKS / "closed_loop"


@pytest.fixture(scope="module")
def benchmark():
    return load_script("closed_loop")


@pytest.fixture(scope="module")
def runs():
    return json.loads((FOLDER / "results.json").read_text())["runs"]


def test_results_md_is_rendered_from_results_json(benchmark, runs):
    assert benchmark.render(runs) == (FOLDER / "results.md").read_text()


def test_each_run_is_filed_under_its_own_configuration(benchmark, runs):
    # A run with other couplings or sensing must not replace the default configuration's.
    for key, run in runs.items():
        meta = run["meta"]
        budget = next(b for b, epochs in benchmark.BUDGETS.items()
                      if epochs == meta["setup"]["estimator_params"].get("max_epochs"))
        seeds = meta.get("seeds", list(range(10)))  # runs before --first-seed: 0-9
        assert key == benchmark.run_key(budget, meta["couplings"], meta["sensing"], seeds)
        assert not meta["revision"].endswith("-dirty")


def test_run_keys_and_their_order(benchmark):
    default = benchmark.run_key("reduced", benchmark.COUPLINGS, benchmark.SENSING)
    learned = benchmark.run_key("reduced", "g,g-rollout", benchmark.SENSING)
    onboard = benchmark.run_key("default", benchmark.COUPLINGS, ("onboard",))
    assert default == "reduced"
    assert len({default, learned, onboard}) == 3
    full = benchmark.run_key("default", benchmark.COUPLINGS, ("full",))
    sensing = {default: benchmark.SENSING, learned: benchmark.SENSING,
               onboard: ("onboard",), full: ("full",)}
    runs = {key: {"meta": {"sensing": list(sensing[key])}}
            for key in (onboard, learned, default, full)}
    assert benchmark.ordered(runs) == [default, learned, full, onboard]
    # The figure shows the default budget with onboard sensing, where the couplings matter.
    assert benchmark.figure_key(runs) == onboard
    runs.pop(onboard)
    assert benchmark.figure_key(runs) == full
    assert benchmark.figure_key({k: runs[k] for k in (learned, default)}) == default


def test_a_replication_on_other_seeds_gets_its_own_key(benchmark):
    assert benchmark.run_key("reduced", benchmark.COUPLINGS, benchmark.SENSING,
                             range(10, 20)) == "reduced, seeds 10-19"


def test_the_primary_family_is_corrected_over_its_own_comparisons(benchmark):
    import numpy as np
    import pandas as pd

    rng = np.random.default_rng(0)
    models = ["replay", "prospective a H10", "matched noise a H10", "prospective b H10",
              "matched noise b H10"]
    rows = [{"sensing": "onboard", "plant": "nominal", "model": m, "seed": s,
             "closed_r2": (0.5 if m.startswith("prospective") else 0.0) + rng.normal(0, .01)}
            for m in models for s in range(10)]
    seeds = pd.DataFrame(rows)
    every = benchmark.comparisons(seeds, "closed_r2")
    primary = benchmark.comparisons(seeds, "closed_r2", ("prospective a",))
    assert len(every) == 4
    assert list(primary.index) == ["onboard, nominal: prospective a H10 vs replay",
                                   "onboard, nominal: prospective a H10 vs matched noise a H10"]
    # Same raw p-values, a family half the size: half the correction.
    name = primary.index[0]
    assert primary.loc[name, "pvalue"] == every.loc[name, "pvalue"]
    assert primary.loc[name, "pvalue_corrected"] < every.loc[name, "pvalue_corrected"]
    assert (primary["wins"] == 10).all()
