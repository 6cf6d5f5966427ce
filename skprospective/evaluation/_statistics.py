"""Paired significance tests: Wilcoxon signed-rank with Bonferroni correction.

Dey et al. (TMLR 2025, appendix on statistical significance) test paired scores (over
subjects, tasks or seeds) with the Wilcoxon signed-rank test, Bonferroni-corrected for
the number of comparisons, and mark them with stars.
"""

from dataclasses import asdict, dataclass
from numbers import Integral

import numpy as np
import pandas as pd
from scipy.stats import rankdata, wilcoxon

__all__ = ["Comparison", "compare", "compare_many", "stars"]

_STARS = ((1e-4, "****"), (1e-3, "***"), (1e-2, "**"), (0.05, "*"))


def stars(pvalue):
    """Star notation of a p-value: ``****`` < 1e-4, ``***`` < 1e-3, ``**`` < 1e-2, ``*`` < 0.05, else ``ns``.

    Parameters
    ----------
    pvalue : float
        A (corrected) p-value.

    Returns
    -------
    stars : str
        ``"****"``, ``"***"``, ``"**"``, ``"*"`` or ``"ns"``.

    Examples
    --------
    >>> [stars(p) for p in (5e-5, 5e-4, 5e-3, 0.04, 0.05)]
    ['****', '***', '**', '*', 'ns']
    """
    for threshold, mark in _STARS:
        if pvalue < threshold:
            return mark
    return "ns"


def _rank_biserial(diff):
    """Matched-pairs rank-biserial correlation of paired differences (zeros dropped)."""
    diff = diff[diff != 0]
    if diff.size == 0:
        return 0.0
    ranks = rankdata(np.abs(diff))
    positive, negative = ranks[diff > 0].sum(), ranks[diff < 0].sum()
    return float((positive - negative) / (positive + negative))


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    The parameters are kept as attributes of the same names.

    Parameters
    ----------
    statistic : float
        Wilcoxon statistic as returned by :func:`scipy.stats.wilcoxon`.
    pvalue : float
        Uncorrected p-value.
    pvalue_corrected : float
        Bonferroni-corrected p-value, ``min(1, pvalue * n_comparisons)``.
    effect_size : float
        Matched-pairs rank-biserial correlation in [-1, 1]; positive when ``a`` tends
        to exceed ``b``.
    stars : str
        Star notation of ``pvalue_corrected``.
    n : int
        Number of pairs.
    n_comparisons : int
        Bonferroni factor.
    median_difference : float
        Median of ``a - b``.
    alternative : str
        The alternative hypothesis tested (``"two-sided"``, ``"greater"``, ``"less"``).
    """

    statistic: float
    pvalue: float
    pvalue_corrected: float
    effect_size: float
    stars: str
    n: int
    n_comparisons: int
    median_difference: float
    alternative: str

    def to_dict(self):
        """The fields as a plain dict.

        Returns
        -------
        fields : dict
            Field name to value (JSON-friendly).
        """
        return asdict(self)


def compare(scores_a, scores_b, n_comparisons=1, alternative="two-sided", *, zero_method="wilcox"):
    """Paired Wilcoxon signed-rank test of two sets of scores with Bonferroni correction.

    Parameters
    ----------
    scores_a, scores_b : array-like of shape (n_pairs,)
        Paired scores (e.g. R² of two models on the same subjects, tasks or seeds).
    n_comparisons : int, default=1
        Number of comparisons in the family; the p-value is multiplied by it (capped at
        1).
    alternative : {"two-sided", "greater", "less"}, default="two-sided"
        ``"greater"`` tests whether ``a - b`` is shifted above zero.
    zero_method : {"wilcox", "pratt", "zsplit"}, default="wilcox"
        Handling of zero differences, passed to :func:`scipy.stats.wilcoxon`.

    Returns
    -------
    result : Comparison
        Statistic, raw and corrected p-values, effect size, stars.

    Notes
    -----
    The effect size is the matched-pairs rank-biserial correlation
    ``r = (T+ - T-) / (T+ + T-)``, where ``T+`` and ``T-`` are the sums of the ranks of
    ``|a - b|`` over the positive and negative differences (zero differences dropped).
    ``r = 1`` means ``a > b`` in every pair, ``r = -1`` the opposite. With few pairs
    the smallest attainable two-sided p-value is ``2 / 2**n`` (0.0625 for 5 pairs), so
    significance needs enough subjects or seeds.

    Examples
    --------
    >>> a = [0.91, 0.95, 0.95, 0.97, 0.94, 0.96, 0.98, 0.93]
    >>> b = [0.88, 0.93, 0.93, 0.94, 0.92, 0.92, 0.97, 0.94]
    >>> result = compare(a, b, n_comparisons=2)
    >>> round(result.pvalue, 4), round(result.pvalue_corrected, 4), result.stars
    (0.0156, 0.0312, '*')
    >>> round(result.effect_size, 3)
    0.944
    """
    a = np.asarray(scores_a, dtype=np.float64).ravel()
    b = np.asarray(scores_b, dtype=np.float64).ravel()
    if a.shape != b.shape:
        raise ValueError(f"scores_a and scores_b must be paired (same length), got {a.size} and {b.size}.")
    if not isinstance(n_comparisons, Integral) or n_comparisons < 1:
        raise ValueError(f"n_comparisons must be a positive int, got {n_comparisons!r}.")
    res = wilcoxon(a, b, alternative=alternative, zero_method=zero_method)
    p = float(res.pvalue)
    corrected = min(1.0, p * n_comparisons)
    return Comparison(
        statistic=float(res.statistic),
        pvalue=p,
        pvalue_corrected=corrected,
        effect_size=_rank_biserial(a - b),
        stars=stars(corrected),
        n=int(a.size),
        n_comparisons=int(n_comparisons),
        median_difference=float(np.median(a - b)),
        alternative=alternative,
    )


def compare_many(pairs, alternative="two-sided", **params):
    """Several paired comparisons at once, Bonferroni-corrected for their number.

    Parameters
    ----------
    pairs : dict of str -> (scores_a, scores_b)
        One entry per comparison, e.g. ``{"prospective vs replay": (r2_p, r2_r), ...}``.
    alternative : {"two-sided", "greater", "less"}, default="two-sided"
    **params
        Passed to :func:`compare` (``zero_method``).

    Returns
    -------
    table : pandas.DataFrame
        One row per comparison (index: its name), with the fields of
        :class:`Comparison`; ``n_comparisons`` is ``len(pairs)``.

    Examples
    --------
    >>> a = [0.91, 0.95, 0.95, 0.97, 0.94, 0.96, 0.98, 0.93]
    >>> b = [0.88, 0.93, 0.93, 0.94, 0.92, 0.92, 0.97, 0.94]
    >>> table = compare_many({"a vs b": (a, b), "b vs a": (b, a)})
    >>> table["stars"].tolist()
    ['*', '*']
    """
    m = len(pairs)
    rows = {name: compare(a, b, n_comparisons=m, alternative=alternative, **params).to_dict()
            for name, (a, b) in pairs.items()}
    return pd.DataFrame.from_dict(rows, orient="index")
