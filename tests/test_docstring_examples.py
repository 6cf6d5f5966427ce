"""Every Examples section in the package runs and shows what it claims."""

import dataclasses
import doctest
import importlib
import inspect
import pkgutil

import matplotlib
import pytest

import skprospective

matplotlib.use("Agg")

MODULES = sorted(
    info.name
    for info in pkgutil.walk_packages(skprospective.__path__, prefix="skprospective.")
    if not info.name.endswith("__main__")
)


@pytest.mark.parametrize("name", MODULES)
def test_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(
        module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False
    )
    assert result.failed == 0


def _shows_usage(obj):
    doc = obj.__doc__ or ""
    # A record type (report, result) has nothing to show; a pointer to the example
    # of the object it goes with counts.
    return dataclasses.is_dataclass(obj) or ">>>" in doc or "See :" in doc


def test_public_objects_have_examples():
    """Public classes and functions exported at package level show how they are used."""
    missing = []
    # simulation: its names were checked as part of evaluation before they moved there.
    for package in ("skprospective", "skprospective.preprocessing", "skprospective.metrics",
                    "skprospective.evaluation", "skprospective.simulation",
                    "skprospective.datasets", "skprospective.deploy", "skprospective.nn"):
        module = importlib.import_module(package)
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if (inspect.isclass(obj) or inspect.isfunction(obj)) and not _shows_usage(obj):
                missing.append(f"{package}.{name}")
    assert not missing, f"no runnable example: {missing}"
