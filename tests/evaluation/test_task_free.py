"""Mode-recognition metrics and the stitched-stream protocol."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective import TaskIncrementalRegressor
from skprospective.evaluation import (
    mode_metrics,
    steady_state_mask,
    stitch_stream,
    task_free_evaluation,
    task_stream,
)


def test_metrics_of_a_hand_made_sequence():
    true = ["walk"] * 20 + ["stairs"] * 20 + ["walk"] * 20
    # Follows the first change 3 samples late, never follows the second, and makes one
    # wrong switch (to "sit") inside the first walking part.
    decided = (["walk"] * 5 + ["sit"] * 2 + ["walk"] * 16 + ["stairs"] * 37)
    m = mode_metrics(true, decided, sample_rate=10, labels=["walk", "stairs", "sit"])
    assert len(m["switch_delays"]) == 2  # one per true change
    assert m["switch_delays"][0] == pytest.approx(0.3)
    assert np.isnan(m["switch_delays"][1]) and m["missed_changes"] == 1
    assert m["mean_switch_delay"] == pytest.approx(0.3)
    assert m["switches"] == 3 and m["false_switches"] == 1  # to sit; back to walk is right
    assert m["false_switches_per_minute"] == pytest.approx(1 / (60 / 10 / 60))
    # 0.5 s into the stream: steady locomotion; 16 of each part's 20 samples are steady.
    assert m["steady_false_switches"] == 1
    assert m["steady_false_switches_per_minute"] == pytest.approx(1 / (48 / 10 / 60))
    assert m["confusion"].loc["walk", "sit"] == 2
    assert m["confusion"].loc["walk", "stairs"] == 20
    assert m["confusion"].loc["stairs", "stairs"] == 17
    assert m["balanced_accuracy"] == pytest.approx(np.mean([18 / 40, 17 / 20]))


def test_steady_state_is_counted_in_whole_samples():
    # Exactly 0.3 s after a change is not "more than 0.3 s" (a running sum of 0.01 is).
    for rate in (10, 100, 120):
        steady = steady_state_mask(["a"] * rate, rate, after=0.3)
        assert steady.argmax() == int(0.3 * rate) + 1, rate


@settings(max_examples=60, deadline=None)
@given(labels=st.lists(st.sampled_from("abc"), min_size=1, max_size=80),
       rate=st.sampled_from([10.0, 60.0, 100.0]), k=st.integers(0, 12))
def test_steady_state_starts_after_the_given_seconds_past_each_change(labels, rate, k):
    after = (k + 0.5) / rate  # between two samples, so rounding cannot decide
    steady = steady_state_mask(labels, rate, after=after)
    last_change = 0
    for i in range(len(labels)):
        if i and labels[i] != labels[i - 1]:
            last_change = i
        assert steady[i] == ((i - last_change) / rate > after), i


def test_steady_state_mask_refuses_bad_input():
    with pytest.raises(ValueError, match="sample_rate"):
        steady_state_mask(["a", "b"], 0)
    with pytest.raises(ValueError, match="1-D"):
        steady_state_mask([["a", "b"]], 10)


def test_a_wrong_mode_on_the_way_to_the_new_one_is_a_transition_error_not_a_steady_one():
    true = ["walk"] * 30 + ["stairs"] * 30
    # 0.1 s after the change a wrong mode ("run") for 0.1 s, then the right one.
    decided = ["walk"] * 31 + ["run"] + ["stairs"] * 28
    m = mode_metrics(true, decided, sample_rate=10)
    assert m["false_switches"] == 1 and m["steady_false_switches"] == 0
    assert m["steady_false_switches_per_minute"] == 0
    # Counted as steady once the allowance is shorter than the 0.1 s it came after.
    assert mode_metrics(true, decided, sample_rate=10,
                        steady_after=0.05)["steady_false_switches"] == 1


@settings(max_examples=60, deadline=None)
@given(true=st.lists(st.sampled_from("ab"), min_size=2, max_size=60),
       decided=st.lists(st.sampled_from("abc"), min_size=60, max_size=60),
       after=st.sampled_from([0.0, 0.15, 0.3, 10.0]))
def test_steady_false_switches_are_the_wrong_switches_in_steady_state(true, decided, after):
    decided = decided[:len(true)]
    m = mode_metrics(true, decided, sample_rate=10, steady_after=after)
    steady = steady_state_mask(true, 10, after=after)
    wrong = [i for i in range(1, len(true))
             if decided[i] != decided[i - 1] and decided[i] != true[i]]
    assert m["false_switches"] == len(wrong)
    assert m["steady_false_switches"] == sum(steady[i] for i in wrong) <= len(wrong)
    if steady.any():
        assert m["steady_false_switches_per_minute"] == pytest.approx(
            m["steady_false_switches"] / (steady.sum() / 10 / 60))
    else:  # no steady locomotion at all: no rate
        assert np.isnan(m["steady_false_switches_per_minute"])


def test_perfect_decisions_score_perfectly():
    true = np.repeat(["a", "b", "a"], 30)
    m = mode_metrics(true, true, sample_rate=100)
    assert m["balanced_accuracy"] == 1.0 and m["false_switches"] == 0
    assert np.all(m["switch_delays"] == 0)


def test_metrics_refuse_mismatched_lengths():
    with pytest.raises(ValueError, match="same length"):
        mode_metrics(["a", "b"], ["a"], sample_rate=10)
    with pytest.raises(ValueError, match="steady_after"):
        mode_metrics(["a", "b"], ["a", "b"], sample_rate=10, steady_after=-0.1)


def _two_modes():
    t = np.arange(1200) / 100
    task = np.repeat(["slow", "fast"], 600)
    phase = 2 * np.pi * t * np.where(task == "slow", 0.8, 2.0)
    # The two modes differ in a sensor's level, so a recogniser can tell them apart.
    X = np.c_[np.sin(phase), np.cos(phase), np.where(task == "slow", -1.0, 1.0)]
    y = 30 * np.sin(phase + np.where(task == "slow", 0.4, 1.2))
    return task_stream(X, y, task)


def test_stitching_keeps_order_and_lengths():
    stream = _two_modes()
    X, y, task = stitch_stream(stream, order=["fast", "slow"], repeats=2)
    n_fast, n_slow = len(stream["fast"][2]), len(stream["slow"][2])
    assert len(X) == len(y) == len(task) == 2 * (n_fast + n_slow)
    assert task[0] == "fast" and task[n_fast] == "slow"
    np.testing.assert_array_equal(X[:n_fast], stream["fast"][2])
    with pytest.raises(ValueError, match="Unknown task"):
        stitch_stream(stream, order=["run"])


def test_task_free_protocol_on_distinct_modes():
    est = TaskIncrementalRegressor(window=8, max_epochs=15, min_steps=0, random_state=0)
    scores = task_free_evaluation(est, _two_modes(), sample_rate=100, dwell=0.05,
                                  repeats=2)
    assert list(scores.index) == ["oracle", "auto", "switched", "soft", "shared_head"]
    assert scores.loc["switched", "balanced_accuracy"] > 0.9
    assert scores.loc["switched", "r2"] > scores.loc["oracle", "r2"] - 0.05
    # Dwell turns window-by-window flicker into fewer switches, never more.
    assert scores.loc["switched", "switches"] <= scores.loc["auto", "switches"]


def test_a_stream_of_one_mode_is_scored_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = mode_metrics(["walk"] * 20, ["walk"] * 20, sample_rate=10)
    assert m["balanced_accuracy"] == 1.0 and m["confusion"].shape == (1, 1)
    assert m["false_switches"] == 0 and m["missed_changes"] == 0
