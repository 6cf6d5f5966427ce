"""Mode decisions over time: dwell, hold while uncertain, rate-limited head switches."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective.deploy import ModeSwitcher, decide_modes

LABELS = ["walk", "stairs", "sit"]


def _proba(runs, confident=0.95, unsure=0.5):
    """Rows of probabilities from (mode index, is_confident, length) runs."""
    rows = []
    for mode, sure, length in runs:
        row = np.full(len(LABELS), (1 - (confident if sure else unsure)) / (len(LABELS) - 1))
        row[mode] = confident if sure else unsure
        rows += [row] * length
    return np.array(rows)


RUNS = st.lists(st.tuples(st.integers(0, 2), st.booleans(), st.integers(1, 12)),
                min_size=1, max_size=12)


@settings(max_examples=150, deadline=None)
@given(runs=RUNS, dwell_samples=st.integers(1, 6))
def test_switches_exactly_after_the_dwell_time_and_never_inside_it(runs, dwell_samples):
    proba = _proba(runs)
    rate = 100.0
    modes = decide_modes(proba, LABELS, rate, threshold=0.8, dwell=dwell_samples / rate,
                         period=None)
    best = np.array(LABELS, dtype=object)[proba.argmax(axis=1)]
    sure = proba.max(axis=1) >= 0.8
    assert modes[0] == best[0]
    for i in range(1, len(modes)):
        if modes[i] != modes[i - 1]:
            # Inside the dwell time no switch: the last dwell_samples were all the new mode.
            assert i + 1 >= dwell_samples
            window = slice(i + 1 - dwell_samples, i + 1)
            assert np.all(best[window] == modes[i]) and np.all(sure[window])
        else:
            # ...and when they were (and the run started after the mode was in force),
            # the switch happened.
            start = i + 1 - dwell_samples
            if start >= 1 and modes[i] != best[i] and np.all(best[start:i + 1] == best[i]) \
                    and np.all(sure[start:i + 1]) and best[start - 1] != best[i] \
                    and np.all(modes[start - 1:i] == modes[i]):
                pytest.fail(f"no switch to {best[i]} at sample {i}")


def test_an_uncertain_recogniser_holds_the_mode():
    proba = _proba([(0, True, 5), (1, False, 50), (2, False, 50)])
    modes = decide_modes(proba, LABELS, 100, threshold=0.8, dwell=0.0, period=None)
    assert set(modes) == {"walk"}


def test_dwell_is_given_in_seconds():
    proba = _proba([(0, True, 10), (1, True, 30)])
    at_100 = decide_modes(proba, LABELS, 100, dwell=0.1, period=None)
    at_200 = decide_modes(proba, LABELS, 200, dwell=0.1, period=None)
    # 0.1 s is 10 samples at 100 Hz and 20 at 200 Hz: the switch comes on the last of them.
    assert list(at_100).index("stairs") == 10 + 10 - 1
    assert list(at_200).index("stairs") == 10 + 20 - 1
    assert ModeSwitcher(LABELS, 200, dwell=0.1).dwell_samples == 20


@settings(max_examples=60, deadline=None)
@given(jump=st.floats(-80, 80), max_rate=st.floats(10, 500), rate=st.sampled_from([100, 250]))
def test_a_switch_never_moves_the_command_faster_than_max_rate(jump, max_rate, rate):
    switcher = ModeSwitcher(["a", "b"], rate, dwell=0.0, max_rate=max_rate)
    heads = np.array([10.0, 10.0 + jump])
    commands = [switcher.step(p, heads)[1][0]
                for p in [[1, 0]] * 3 + [[0, 1]] * int(rate)]
    steps = np.abs(np.diff(commands))
    assert np.all(steps <= max_rate / rate + 1e-9)
    assert switcher.mode == "b" and switcher.n_switches == 1
    if abs(jump) <= max_rate * 0.9:  # one second is enough to arrive
        assert commands[-1] == pytest.approx(heads[1])


def test_without_max_rate_the_head_switches_at_once():
    switcher = ModeSwitcher(["a", "b"], 100, dwell=0.0)
    outputs = [switcher.step(p, [0.0, 30.0])[1][0] for p in [[1, 0], [0, 1]]]
    assert outputs == [0.0, 30.0]


@pytest.mark.parametrize("kwargs, match", [
    ({"sample_rate": 0}, "sample_rate"), ({"threshold": 0}, "threshold"),
    ({"dwell": -1}, "dwell"), ({"max_rate": 0}, "max_rate"), ({"initial": "run"}, "initial"),
    ({"period": 0}, "period"), ({"period": -0.05}, "period"),
    ({"period": float("inf")}, "period"), ({"period": float("nan")}, "period"),
])
def test_bad_parameters_are_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ModeSwitcher(LABELS, **{"sample_rate": 100, **kwargs})


def test_setting_the_mode_by_hand_checks_the_label_and_keeps_its_index():
    switcher = ModeSwitcher(LABELS, 100)
    switcher.mode = LABELS[2]
    assert (switcher.mode, switcher.mode_index) == (LABELS[2], 2)
    with pytest.raises(ValueError, match="not one of"):
        switcher.mode = "swimming"
    assert (switcher.mode, switcher.mode_index) == (LABELS[2], 2)  # left as it was
    switcher.mode = None
    assert switcher.mode_index is None
    # A NaN or infinite probability anywhere is no evidence: the mode holds.
    switcher.mode = LABELS[0]
    for bad in ([np.inf, -np.inf, 0.0], [np.nan, 1.0, 0.0]):
        assert switcher.update(bad) == LABELS[0]


def test_a_non_finite_head_at_a_switch_does_not_stick():
    """A NaN (or inf) head output at the switch leaves no offset behind: the next command
    is the new head's again, not NaN for ever."""
    for bad in (np.nan, np.inf):
        switcher = ModeSwitcher(["a", "b"], 100, dwell=0.0, max_rate=100.0, period=None)
        switcher.step([1.0, 0.0], [bad, 0.0])
        _, command = switcher.step([0.0, 1.0], [bad, 5.0])  # the switch to b
        _, command = switcher.step([0.0, 1.0], [0.0, 5.0])
        assert np.all(np.isfinite(command)) and command[0] == pytest.approx(5.0)


def test_too_long_a_period_for_the_dwell_warns():
    with pytest.warns(UserWarning, match="single recognition"):
        ModeSwitcher(LABELS, 100, dwell=0.05, period=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ModeSwitcher(LABELS, 100)  # the defaults: 4 recognitions
        ModeSwitcher(LABELS, 100, dwell=0.0)  # a switch on the first confident one


def test_wrong_number_of_probabilities_is_a_clear_error():
    with pytest.raises(ValueError, match="Expected 3 probabilities"):
        ModeSwitcher(LABELS, 100).update([0.5, 0.5])
    with pytest.raises(ValueError, match="shape"):
        decide_modes(np.ones((4, 2)) / 2, LABELS, 100)


@settings(max_examples=100, deadline=None)
@given(runs=RUNS, every=st.integers(1, 7), dwell_samples=st.integers(0, 6))
def test_a_period_holds_the_last_probabilities_in_between(runs, every, dwell_samples):
    """With ``period`` only every ``every``-th row is read and it holds until the next:
    the same decisions as on the held probabilities without a period."""
    proba = _proba(runs)
    rate = 100.0
    held = proba[(np.arange(len(proba)) // every) * every]
    kwargs = {"threshold": 0.8, "dwell": dwell_samples / rate}
    with_period = decide_modes(proba, LABELS, rate, period=every / rate, **kwargs)
    assert list(with_period) == list(decide_modes(held, LABELS, rate, period=None,
                                                  **kwargs))
    # Rows between two recognitions are never read.
    noisy = proba.copy()
    noisy[np.arange(len(proba)) % every != 0] = np.nan
    assert list(decide_modes(noisy, LABELS, rate, period=every / rate, **kwargs)) \
        == list(with_period)


def test_the_switcher_says_when_the_recogniser_is_due():
    switcher = ModeSwitcher(LABELS, 250, period=0.02)  # 5 samples
    assert switcher.period_samples == 5
    due = []
    for _ in range(12):
        due.append(switcher.due)
        switcher.update([1, 0, 0] if switcher.due else None)
    assert due == [i % 5 == 0 for i in range(12)]
    assert ModeSwitcher(LABELS, 250, period=None).period_samples == 1
    # The default: 30 ms, whatever the rate.
    assert [ModeSwitcher(LABELS, rate).period_samples for rate in (60, 100, 200, 20)] \
        == [2, 3, 6, 1]
    # Rounded to the nearest sample (halves up), at least one.
    assert [ModeSwitcher(LABELS, 100, period=p).period_samples
            for p in (0.025, 0.035, 0.045, 0.001)] == [3, 4, 5, 1]
    switcher.reset()
    assert switcher.due
    with pytest.raises(ValueError, match="none yet"):
        switcher.update(None)
