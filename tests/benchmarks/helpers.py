"""Where the benchmarks live, and how a test imports one's script (they are not a package)."""

import importlib.util
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def load_script(folder):
    """The module of ``benchmarks/<folder>/run.py``, imported without running ``main``."""
    path = BENCHMARKS / folder / "run.py"
    spec = importlib.util.spec_from_file_location(f"benchmark_{Path(folder).name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
