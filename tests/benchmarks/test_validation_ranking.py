"""The validation-ranking benchmark: its selection arithmetic and rank correlations, and
its report rendered from its results."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.benchmarks.helpers import BENCHMARKS, load_script


@pytest.fixture(scope="module")
def script():
    return load_script("validation_ranking")


def records(valid_last, r2_last, setting="defaults"):
    """Two-task records of one dataset; the first task's numbers are constant."""
    return [{"dataset": "toy", "stream": "s", "setting": setting, "seed": seed,
             "tasks": ["a", "b"], "valid_loss": [0.1, v], "r2": [0.9, r],
             "train_seconds": 1.0}
            for seed, (v, r) in enumerate(zip(valid_last, r2_last))]


@settings(max_examples=50, deadline=None)
@given(pairs=st.lists(st.tuples(st.floats(0, 1), st.floats(-1, 1)), min_size=3, max_size=8))
def test_no_selection_beats_the_best_by_test_nor_falls_below_the_worst(pairs, script):
    scores, outcomes = (np.array(v, dtype=float) for v in zip(*pairs))
    picks = script.selection(scores, outcomes)
    assert picks["by_validation"][0] <= picks["by_test"][0] + 1e-12
    assert outcomes.min() - 1e-12 <= picks["by_validation"][0] <= outcomes.max() + 1e-12
    assert picks["one_seed"][0] == pytest.approx(outcomes.mean())


def test_a_score_that_ranks_the_outcomes_selects_the_best(script):
    r2_last = np.array([0.70, 0.95, 0.80, 0.85, 0.90])
    row, = script.summarise(records(1 - r2_last, r2_last))
    rho, _ = row["rho_last_r2"]
    assert rho == pytest.approx(-1.0)
    picks = row["select_last_r2"]
    assert picks["by_validation"] == pytest.approx(picks["by_test"])
    assert picks["by_validation"][0] > picks["one_seed"][0]


def test_a_score_that_ranks_them_backwards_selects_the_worst(script):
    r2_last = np.array([0.70, 0.95, 0.80, 0.85, 0.90])
    row, = script.summarise(records(r2_last, r2_last))
    assert row["rho_last_r2"][0] == pytest.approx(1.0)
    assert row["select_last_r2"]["by_validation"][0] < row["select_last_r2"]["one_seed"][0]


def test_results_md_is_rendered_from_results_json(script):
    folder = BENCHMARKS / "validation_ranking"
    results = json.loads((folder / "results.json").read_text())
    assert script.render(results) == (folder / "results.md").read_text()
    assert not results["meta"]["revision"].endswith("-dirty")
    assert {r["setting"] for r in results["records"]} == set(script.SETTINGS)
