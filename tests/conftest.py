import os
from pathlib import Path

import pytest
import torch

from tests.helpers import make_gait

# Two cores: one torch thread per test process keeps timings sane and results deterministic.
torch.set_num_threads(1)

SHARED_DATASETS = Path(os.environ.get(
    "SKPROSPECTIVE_SHARED_DATASETS",
    Path(__file__).resolve().parents[1].parent / "shared" / "datasets",
))


@pytest.fixture(scope="session")
def shared_datasets():
    """Path of ../shared/datasets; skips the test with a reason when it is absent."""
    if not SHARED_DATASETS.is_dir():
        pytest.skip(f"real datasets folder not found at {SHARED_DATASETS}")
    return SHARED_DATASETS


@pytest.fixture(scope="session")
def gait():
    """Three synthetic gait tasks (labelled synthetic), two trials each: X, y, task, sequence."""
    return make_gait()
