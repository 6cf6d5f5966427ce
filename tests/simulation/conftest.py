import pytest

from skprospective.datasets import load_opencap_activities, residual_limb


@pytest.fixture(scope="session")
def opencap_coarse():
    """The bundled OpenCap recording with its coarse task labels (real data)."""
    return load_opencap_activities(tasks="coarse")


@pytest.fixture(scope="module", params=["full", "onboard"])
def scenario(request, opencap_coarse):
    """The residual-limb scenario with the device's own sensors (both sensor sets)."""
    return residual_limb(opencap_coarse, device_sensors=True, sensors=request.param)
