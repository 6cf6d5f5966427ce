"""Which code produced a result: for benchmark reports."""

import os
import platform
import subprocess
from pathlib import Path


def code_revision(path=None):
    """Short git commit of the package source, with ``-dirty`` if it has local edits.

    Edits of the benchmark scripts (``benchmarks/**/*.py`` of the checkout) count too:
    a recorded result depends on the script that produced it as much as on the
    package, while the results those scripts write do not make a tree dirty.

    Parameters
    ----------
    path : path-like, default=None
        Any path inside the checkout (default: this package's folder).

    Returns
    -------
    revision : str
        ``"unknown"`` outside a git checkout.

    Examples
    --------
    >>> isinstance(code_revision(), str)
    True
    """
    package = Path(__file__).resolve().parent
    where = Path(path) if path is not None else package

    def git(*args):
        return subprocess.run(["git", "-C", str(where), *args], capture_output=True,
                              text=True, check=True).stdout.strip()

    try:
        dirty = git("status", "--porcelain", "--", str(package),
                    ":(top,glob)benchmarks/**/*.py")
        return git("rev-parse", "--short", "HEAD") + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def environment():
    """What the numbers of a run depend on beyond the code: CPU and library builds.

    The same revision and seed give the same model only in the same environment (float
    kernels differ between CPUs and builds, and training amplifies the last digits), so
    a run records it beside its revision.

    Returns
    -------
    environment : dict
        ``cpu`` (the model name, or the architecture where it is unknown), ``cores``,
        ``simd`` (the vector instructions torch's CPU kernels use here, e.g.
        ``"AVX2"``), and the versions of ``python``, ``torch`` and ``numpy``.

    Examples
    --------
    >>> sorted(environment())
    ['cores', 'cpu', 'numpy', 'python', 'simd', 'torch']
    """
    # Imported here: revisions are asked for where torch is not needed.
    import numpy
    import torch

    cpu = platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            names = [line.split(":", 1)[1].strip() for line in info
                     if line.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(),
            "simd": torch.backends.cpu.get_cpu_capability(),
            "python": platform.python_version(), "torch": torch.__version__,
            "numpy": numpy.__version__}
