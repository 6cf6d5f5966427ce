import uuid

import numpy as np
import pytest
from can.interfaces.virtual import VirtualBus

from tests.helpers import incremental


def gait_series(n=400, n_features=3, seed=0):
    """Smooth periodic sensor-like signals and two joint angles (knee, ankle) in degrees."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    phase = 2 * np.pi * t
    X = np.c_[np.sin(phase), np.cos(phase), np.sin(2 * phase)][:, :n_features]
    X = X + 0.05 * rng.normal(size=X.shape)
    y = np.c_[30 + 25 * np.sin(phase + 0.4), 5 + 10 * np.sin(phase - 0.3)]
    return X, y


@pytest.fixture(scope="session")
def series():
    return gait_series()


@pytest.fixture(scope="session")
def knee_ankle_model(series):
    """Two outputs (knee, ankle), two tasks learned one after the other."""
    X, y = series
    est = incremental()
    est.partial_fit(X[:200], y[:200], task="walk")
    est.partial_fit(X[200:], y[200:], task="stairs")
    return est


@pytest.fixture(scope="session")
def ankle_model(series):
    """One task, 1-D target (ankle only)."""
    X, y = series
    return incremental().fit(X, y[:, 1])


@pytest.fixture
def channel():
    """A virtual-bus channel of its own for each test (no crosstalk between tests)."""
    return f"test-{uuid.uuid4().hex[:12]}"


class FlakyBus(VirtualBus):
    """A real virtual bus whose ``send`` raises on chosen calls: a fault injector."""

    def __init__(self, channel, fail_on=None, **kwargs):
        super().__init__(channel=channel, **kwargs)
        self.fail_on = dict(fail_on or {})
        self.calls = 0

    def send(self, msg, timeout=None):
        call = self.calls
        self.calls += 1
        if call in self.fail_on:
            raise self.fail_on[call](f"injected fault on send #{call}")
        super().send(msg, timeout=timeout)


@pytest.fixture
def flaky_bus():
    buses = []

    def make(channel, fail_on=None):
        bus = FlakyBus(channel, fail_on)
        buses.append(bus)
        return bus

    yield make
    for bus in buses:
        bus.shutdown()
