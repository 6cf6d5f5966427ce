"""The stream command runs the deployment chain: it shares the deploy tests' fixtures."""

from tests.deploy.conftest import channel, knee_ankle_model, series  # noqa: F401
