"""
Testing the paper's claims: the ``reproduce`` report
=====================================================

:func:`~skprospective.evaluation.reproduce` (the ``skprospective reproduce`` command)
trains every model the claims of Dey et al. (TMLR 2025) need, over seeds, compares them
with paired Wilcoxon tests (Bonferroni over each section's comparisons) and writes a
self-contained report: ``report.html``, ``report.md``, ``figures/*.png`` and
``results.json``. Each section gets a verdict — holds, does not hold or inconclusive —
by a rule the report prints.

``reproduce("quick")`` takes about ten minutes on two cores, too long for this page, so
the example runs the test suite's private *tiny* configuration: two seeds, the first two
OpenCap activities, one epoch per task, no closed-loop study. Its numbers only show the
shape of the result; they say nothing about the paper's claims. Read a real report for
that (``bash scripts/main.sh``, or ``benchmarks/reproduce/``).
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from skprospective.evaluation import ReproduceResult, reproduce

out = Path(tempfile.mkdtemp()) / "report"
# ``config`` is private (the test suite's tiny preset), not a stable interface.
result = reproduce("quick", seeds=2, out=out, n_jobs=1, progress=False,
                   config={"preset": "tiny"})
print(sorted(p.name for p in out.iterdir()))

# %%
# One row per claim and dataset. With two seeds the smallest possible two-sided Wilcoxon
# p is 0.5, so nothing can "hold": a claim either does not hold (the 95 % interval
# excludes a benefit of +0.005 R²) or stays inconclusive. ``--full`` runs 10 seeds.
print(result.section_verdicts[["section", "dataset", "verdict", "summary"]]
      .to_string(index=False))

# %%
# Every table is a DataFrame, and ``results.json`` gives them back unchanged.
again = ReproduceResult.load(out / "results.json")
table = again.tables["strategies/opencap/r2_per_task"]
print(table[table["task"] == "mean over tasks"].to_string(index=False))

# %%
# The comparisons of section 2 (Table 1C): prospective rehearsal against each other
# strategy, as the mean paired difference in R² and its 95 % t-interval over seeds.
comparisons = again.sections[[s.key for s in again.sections].index("strategies")].comparisons
y = np.arange(len(comparisons))
fig, ax = plt.subplots(figsize=(6.4, 3.0), layout="constrained")
ax.errorbar(comparisons["mean_diff"], y,
            xerr=[comparisons["mean_diff"] - comparisons["ci_low"],
                  comparisons["ci_high"] - comparisons["mean_diff"]],
            fmt="o", color="#D55E00", capsize=3)
ax.axvline(0.0, color="0.2", lw=0.9)
ax.axvline(0.005, color="0.2", lw=0.9, ls="--", label="smallest effect worth having")
ax.set_yticks(y, comparisons["comparison"])
ax.invert_yaxis()
ax.set_xlabel("ΔR² (prospective − other), mean and 95 % interval over 2 seeds")
ax.set_title("Table 1C on the tiny configuration (illustration only)")
ax.legend(loc="lower right", fontsize=8)
plt.show()

# %%
# Look at where each interval lies relative to the dashed line: wholly left of it, the
# data exclude a benefit of 0.005 R² ("does not hold"); straddling it, inconclusive.
# Two seeds and one epoch give wide intervals; the report's figures and tables are the
# same kind of view of a real run.
