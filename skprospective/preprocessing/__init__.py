"""Preprocessing: causal windowing and test-time Gaussian input noise."""

import warnings

from ._noise import GaussianNoise
from ._windows import CausalWindows, causal_window_indices, causal_windows, segment_starts

__all__ = [
    "CausalWindows",
    "GaussianNoise",
    "causal_window_indices",
    "causal_windows",
    "segment_starts",
]


def __getattr__(name):
    # FGSM wraps a fitted estimator and needs y: an attack used in evaluation, not a
    # transformer. The old import path keeps working for one release.
    if name == "FGSM":
        warnings.warn(
            "skprospective.preprocessing.FGSM moved to skprospective.evaluation.FGSM; the "
            "old import path will be removed in skprospective 0.3.",
            FutureWarning, stacklevel=2,
        )
        from ..evaluation import FGSM

        globals()["FGSM"] = FGSM  # warn once: later look-ups find the name directly
        return FGSM
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
