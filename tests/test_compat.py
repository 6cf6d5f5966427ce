"""import_nolds: the import works, its warning is silenced, its failure is explained."""

import subprocess
import sys

import pytest

from skprospective import _compat
from skprospective._compat import import_nolds


def test_import_nolds_returns_the_module():
    nolds = import_nolds()
    assert callable(nolds.lyap_e)


def test_import_nolds_silences_only_the_pkg_resources_warning():
    # A fresh interpreter, since nolds is imported (and warns) only once per process;
    # _compat is loaded from its file so that the package (and torch) is not imported.
    code = (
        "import importlib.util, warnings; warnings.simplefilter('error');"
        f"spec = importlib.util.spec_from_file_location('c', {_compat.__file__!r});"
        "c = importlib.util.module_from_spec(spec); spec.loader.exec_module(c);"
        "c.import_nolds(); warnings.warn('other', UserWarning)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "pkg_resources" not in proc.stderr
    assert "UserWarning: other" in proc.stderr  # other warnings are untouched


def test_import_nolds_failure_explains_the_fix(monkeypatch):
    monkeypatch.setitem(sys.modules, "nolds", None)  # makes `import nolds` raise ImportError
    with pytest.raises(ImportError, match=r"nolds==0\.6\.2.*setuptools") as info:
        import_nolds()
    assert "pip install" in str(info.value)
    assert isinstance(info.value.__cause__, ImportError)


def test_import_nolds_wraps_non_import_errors(monkeypatch):
    # nolds 0.6.3 fails at import time with a resource-lookup error, not an ImportError.
    import importlib

    def broken(name, *args):
        raise FileNotFoundError("nolds/datasets/brown72.npy")

    monkeypatch.setattr(importlib, "import_module", broken)
    with pytest.raises(ImportError, match="brown72"):
        import_nolds()
