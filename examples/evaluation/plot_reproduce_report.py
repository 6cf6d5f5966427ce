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
# ``config`` is private (the test suite's tiny preset), not a stable interface; here it
# also keeps four models only, so the sections needing the others report "not run".
result = reproduce("quick", seeds=2, out=out, n_jobs=1, progress=False,
                   config={"preset": "tiny", "models": ("replay", "prospective", "none",
                                                        "ridge")})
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
table = again.tables["floor/opencap/r2_per_task"]
print(table[table["task"] == "mean over tasks"].to_string(index=False))

# %%
# ``verdicts`` has one row per comparison. Plot those measured in R² (sections 2 and 10:
# prospective rehearsal against the other strategies and the per-task Ridge) as the mean
# paired difference and its 95 % t-interval over seeds, coloured by verdict.
rows = again.verdicts
rows = rows[rows["section"].isin([2, 10]) & (rows["n"] > 0)].reset_index(drop=True)
shades = {"holds": "#1b7e2b", "does not hold": "#b22222", "inconclusive": "#c28a00"}
fig, ax = plt.subplots(figsize=(6.4, 2.8), layout="constrained")
for i, row in rows.iterrows():
    c = shades.get(row["verdict"], "0.5")
    ax.plot([row["ci_low"], row["ci_high"]], [i, i], color=c, lw=1.6)
    ax.plot(row["mean_diff"], i, "o", color=c)
for verdict, c in shades.items():
    ax.plot([], [], "o-", color=c, label=verdict)
ax.axvline(0.0, color="0.2", lw=0.9)
ax.axvline(0.005, color="0.2", lw=0.9, ls="--")
ax.set_yticks(np.arange(len(rows)), [f"§{s}: {c}" for s, c in
                                     zip(rows["section"], rows["comparison"], strict=True)])
ax.invert_yaxis()
ax.set_xlabel("ΔR² (prospective − other), mean and 95 % interval over 2 seeds")
ax.set_title("Tiny configuration: shape of the result only")
ax.legend(loc="lower right", fontsize=8)
plt.show()

# %%
# Look at where each interval lies relative to the dashed line (+0.005 R², the smallest
# effect worth having): wholly left of it, the data exclude such a benefit ("does not
# hold"); straddling it, inconclusive. One epoch and two seeds give wide intervals and
# under-trained models; the report's overview figure is the same view of a real run.
