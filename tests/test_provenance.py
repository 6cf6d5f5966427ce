"""What a recorded result names as its code: the commit, dirty when the package or a
benchmark script has local edits, not when a benchmark has written its results."""

import shutil
import uuid
from pathlib import Path

import pytest

from skprospective._provenance import code_revision

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def probe_folder():
    if code_revision() == "unknown":
        pytest.skip("not a git checkout")  # an installed wheel has no commit to name
    folder = REPO / "benchmarks" / f"_probe_{uuid.uuid4().hex}"  # "_": not a benchmark
    folder.mkdir()
    yield folder
    shutil.rmtree(folder)


def test_an_edited_benchmark_script_makes_the_revision_dirty(probe_folder):
    before = code_revision()
    (probe_folder / "run.py").write_text("print('changed')\n")
    assert code_revision().endswith("-dirty")
    assert code_revision(probe_folder).endswith("-dirty")  # asked from inside benchmarks/
    (probe_folder / "run.py").unlink()
    assert code_revision() == before


def test_results_a_benchmark_writes_leave_the_revision_as_it_was(probe_folder):
    before = code_revision()
    (probe_folder / "results.json").write_text("{}\n")
    (probe_folder / "results.md").write_text("# results\n")
    assert code_revision() == before
