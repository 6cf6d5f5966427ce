import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skprospective.deploy import LimiterReport, SafetyLimiter


def test_clamps_rate_limits_and_counts():
    lim = SafetyLimiter(lower=-10, upper=60, max_rate=100, rate_hz=100)  # 1 deg per step
    assert lim.max_step.tolist() == [1.0]
    out = [lim.limit(v, now=i * 0.01)[0] for i, v in enumerate([0.5, 5.0, 1e9, -1e9])]
    assert out == [0.5, 1.5, 2.5, 1.5]
    rep = lim.report()
    assert isinstance(rep, LimiterReport)
    assert rep.steps == 4
    assert rep.clamped == (2,)
    assert rep.rate_limited == (3,)
    assert rep.interventions == 5


def test_first_command_ramps_from_initial():
    lim = SafetyLimiter(0, 90, max_rate=200, rate_hz=100, initial=40)
    assert lim.limit(50, now=0)[0] == 42
    lim.reset(initial=10)
    assert lim.limit(50, now=0)[0] == 12
    assert lim.report().steps == 1


def test_default_neutral_is_zero_clipped_into_range():
    assert SafetyLimiter(10, 90, 100, 100).neutral.tolist() == [10.0]
    assert SafetyLimiter(-20, 15, 100, 100).neutral.tolist() == [0.0]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_holds_last_safe_command(bad):
    lim = SafetyLimiter(-10, 60, max_rate=1000, rate_hz=100)
    assert lim.limit(7, now=0)[0] == 7
    assert lim.limit(bad, now=0.01)[0] == 7
    assert lim.limit(None, now=0.02)[0] == 7
    rep = lim.report()
    assert rep.non_finite == (1,)
    assert rep.missing == 1


def test_huge_python_int_is_treated_as_non_finite():
    lim = SafetyLimiter(-10, 60, max_rate=1000, rate_hz=100, initial=3)
    assert lim.limit(10 ** 400, now=0)[0] == 3
    assert lim.report().non_finite == (1,)


def test_per_joint_limits_and_partial_nan():
    lim = SafetyLimiter([0, -20], [110, 15], max_rate=[500, 200], rate_hz=100)
    assert lim.n_joints == 2
    out = lim.limit([200.0, np.nan], now=0)
    np.testing.assert_array_equal(out, [5.0, 0.0])
    out = lim.limit([3.0, -100.0], now=0.01)
    np.testing.assert_array_equal(out, [3.0, -2.0])
    rep = lim.report()
    assert rep.clamped == (1, 1)
    assert rep.non_finite == (0, 1)
    with pytest.raises(ValueError, match="2 command"):
        lim.limit([1.0, 2.0, 3.0], now=0.02)


def test_watchdog_hold():
    lim = SafetyLimiter(-10, 60, max_rate=5000, rate_hz=100, watchdog_timeout=0.05)
    assert lim.limit(20, now=0.0)[0] == 20
    held = [lim.limit(None, now=t)[0] for t in (0.03, 0.06, 0.09)]
    assert held == [20, 20, 20]
    rep = lim.report()
    assert rep.watchdog == (2,) and rep.watchdog_trips == (1,)
    # Predictions arriving again end the timeout.
    assert lim.limit(25, now=0.10)[0] == 25
    assert lim.report().watchdog == (2,)


def test_watchdog_ramps_to_neutral_at_ramp_rate():
    lim = SafetyLimiter(-10, 60, max_rate=1000, rate_hz=100, neutral=5, watchdog_timeout=0.05,
                        on_timeout="ramp", ramp_rate=100)
    lim.limit(10, now=0.0)
    assert lim.last_command[0] == 10
    # NaN predictions do not feed the watchdog: it trips after 0.05 s and ramps 1 deg per step.
    out = [lim.limit(np.nan, now=0.01 * k)[0] for k in range(1, 13)]
    assert out[:5] == [10] * 5
    assert out[5:] == [9, 8, 7, 6, 5, 5, 5]
    assert lim.report().watchdog_trips == (1,)


@pytest.mark.parametrize("kwargs, match", [
    ({"lower": 5, "upper": 1}, "lower must be <= upper"),
    ({"neutral": 100}, "neutral must lie inside"),
    ({"initial": -100}, "initial must lie inside"),
    ({"on_timeout": "stop"}, "on_timeout"),
    ({"max_rate": np.nan}, "max_rate must be finite"),
    ({"lower": [0, 1], "upper": [1, 2, 3]}, "different lengths"),
    ({"rate_hz": 0}, "rate_hz"),
    ({"watchdog_timeout": 0}, "watchdog_timeout"),
])
def test_invalid_parameters(kwargs, match):
    params = {"lower": -10, "upper": 60, "max_rate": 100, "rate_hz": 100, **kwargs}
    with pytest.raises(ValueError, match=match):
        SafetyLimiter(**params)


any_float = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
command = st.one_of(st.none(), any_float, st.sampled_from([1e308, -1e308, 1e300, 5e-324]))


@settings(max_examples=300, deadline=None)
@given(
    lower=st.floats(-400, 400),
    span=st.floats(0, 400),
    max_rate=st.floats(0, 1e4),
    rate_hz=st.floats(1, 2000),
    on_timeout=st.sampled_from(["hold", "ramp"]),
    steps=st.lists(st.tuples(command, command, st.floats(0, 0.2)), min_size=1, max_size=60),
)
def test_no_unsafe_value_can_pass(lower, span, max_rate, rate_hz, on_timeout, steps):
    upper = lower + span
    lim = SafetyLimiter([lower, lower], [upper, upper], [max_rate, max_rate / 2], rate_hz,
                        watchdog_timeout=0.05, on_timeout=on_timeout)
    prev = lim.initial.copy()
    now = 0.0
    for a, b, dt in steps:
        now += dt
        out = lim.limit(None if a is None else [a, b if b is not None else a], now=now)
        assert out.shape == (2,)
        assert np.all(np.isfinite(out))
        assert np.all(out >= lim.lower) and np.all(out <= lim.upper)
        assert np.all(np.abs(out - prev) <= lim.max_step)
        prev = out
    rep = lim.report()
    assert rep.steps == len(steps)
    assert rep.interventions >= 0 and math.isfinite(rep.interventions)
