"""The report of :func:`reproduce`: figures (one style), self-contained HTML, Markdown, JSON.

Figures are drawn from a section's tables only, so a report can be redrawn from its
``results.json``. The HTML embeds every figure as a base64 PNG and uses no JavaScript
and no external resources: it opens offline.
"""

import base64
import html
import json
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["add_figures", "figure", "overview_figure", "render_html", "render_markdown",
           "report_style", "write_report"]

TITLE = "Reproducing Dey et al. (TMLR 2025): multitask prospective rehearsal"

#: One colour per model, the same in every figure (Okabe–Ito, colour-blind safe).
COLORS = {
    "prospective": "#D55E00", "replay": "#0072B2", "none": "#999999", "EWC": "#CC79A7",
    "SI": "#F0E442", "PNN": "#009E73", "GEM": "#56B4E9", "Gaussian noise": "#E69F00",
    "matched noise": "#8C564B", "ridge": "#444444", "random forest": "#2CA02C",
    "ground truth": "#000000",
}
_FALLBACK = ("#D55E00", "#0072B2", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442",
             "#999999", "#8C564B", "#444444")

_STYLE = {
    "figure.dpi": 100, "savefig.dpi": 110, "savefig.bbox": "tight",
    "font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "xtick.labelsize": 8,
    "ytick.labelsize": 8, "legend.fontsize": 8, "legend.frameon": False,
    "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.6,
    "axes.spines.top": False, "axes.spines.right": False, "lines.linewidth": 1.6,
    "figure.facecolor": "white", "axes.facecolor": "white",
}


def color(model, i=0):
    """The report's colour of a model (its base name decides: "joint prospective" → prospective)."""
    if model in COLORS:
        return COLORS[model]
    for name in sorted(COLORS, key=len, reverse=True):
        if name in model:
            return COLORS[name]
    return _FALLBACK[i % len(_FALLBACK)]


@contextmanager
def report_style():
    """The one matplotlib style of every report figure (an ``rc_context``).

    Examples
    --------
    >>> import matplotlib
    >>> with report_style():
    ...     matplotlib.rcParams["axes.spines.top"]
    False
    """
    import matplotlib

    with matplotlib.rc_context(_STYLE):
        yield


def figure(nrows=1, ncols=1, size=(6.4, 3.4)):
    """A new figure and axes in the report style (call inside :func:`report_style`).

    Uses :class:`matplotlib.figure.Figure` directly: no pyplot state, no display.

    Examples
    --------
    >>> with report_style():
    ...     fig, ax = figure()
    >>> type(fig).__name__
    'Figure'
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=True)
    return fig, axes


# --------------------------------------------------------------------------- figures


def _save(fig, section, out, name, caption):
    file = Path("figures") / f"s{section.number:02d}_{_slug(section.dataset)}_{name}.png"
    fig.savefig(Path(out) / file)
    section.figures.append({"file": file.as_posix(), "caption": caption})


def _slug(text):
    return "".join(c if c.isalnum() else "-" for c in str(text)).strip("-").lower()


def _mean_rows(table):
    return table[table["task"] == "mean over tasks"].set_index("model")


def _task_dots(table, models, ax, ylabel="R² on held-out data"):
    """Per-task mean ± sd of several models, side by side (the last column is the mean)."""
    tasks = list(dict.fromkeys(table["task"]))
    models = [m for m in models if m in set(table["model"])]
    width = 0.8 / max(1, len(models))
    for i, model in enumerate(models):
        part = table[table["model"] == model].set_index("task").reindex(tasks)
        x = np.arange(len(tasks)) - 0.4 + width * (i + 0.5)
        ax.errorbar(x, part["mean"], yerr=part["sd"].fillna(0), fmt="o", ms=4, capsize=2,
                    color=color(model, i), label=model)
    ax.set_xticks(range(len(tasks)), [t.replace("_", " ") for t in tasks], rotation=30,
                  ha="right")
    ax.axvline(len(tasks) - 1.5, color="0.6", lw=0.8)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("task (last: mean over tasks)")
    low = np.nanmin(table["mean"] - table["sd"].fillna(0))
    ax.set_ylim(max(low - 0.02, -0.5) if np.isfinite(low) else 0, 1.0)
    ax.figure.legend(loc="outside right upper")


def _fig_ablation(section, out):
    table = section.tables["r2_per_task"]
    means = _mean_rows(table)
    groups = [("joint", "task heads", "joint {}"), ("joint", "shared head", "joint {}, shared head"),
              ("incremental", "task heads", "{}"), ("incremental", "shared head", "{}, shared head")]
    fig, ax = figure(size=(6.4, 3.4))
    for k, (rehearsal, label) in enumerate((("replay", "conventional rehearsal"),
                                            ("prospective", "prospective rehearsal"))):
        xs, ys, es = [], [], []
        for g, (_, _, pattern) in enumerate(groups):
            name = pattern.format(rehearsal)
            if name in means.index:
                xs.append(g + (k - 0.5) * 0.38)
                ys.append(means.loc[name, "mean"])
                es.append(np.nan_to_num(means.loc[name, "sd"]))
        ax.bar(xs, ys, width=0.36, yerr=es, capsize=3, color=color(rehearsal), label=label)
    ax.set_xticks(range(4), [f"{a}\n{b}" for a, b, _ in groups])
    ax.set_ylabel("R², mean over tasks")
    finite = means["mean"].dropna()
    if len(finite):
        ax.set_ylim(max(-0.5, min(0.0, finite.min() - 0.1)), min(1.0, finite.max() + 0.05))
    fig.legend(loc="outside right upper")
    _save(fig, section, out, "ablation",
          "Mean R² over tasks after the last task (bars: mean over pairs, whiskers: sd). "
          "Look at whether the orange bar (prospective) is above the blue one in every "
          "group, whether task heads beat the shared head, and how close the "
          "task-incremental groups come to the joint ones.")
    fig, ax = figure(size=(7.2, 3.6))
    _task_dots(table, ["joint prospective", "joint replay", "prospective", "replay",
                       "prospective, shared head", "replay, shared head"], ax)
    _save(fig, section, out, "per_task",
          "Per-task R² (mean ± sd over pairs) of the ablation's models; a claim that holds "
          "'across the board' should show prospective above replay on every task.")


def _fig_compare(section, out, models, name, caption):
    fig, ax = figure(size=(7.2, 3.6))
    _task_dots(section.tables["r2_per_task"], models, ax)
    _save(fig, section, out, name, caption)


def _fig_forgetting(section, out):
    from ._plots import plot_task_matrix
    from ._protocols import ContinualResult

    matrix = section.tables["r2_matrix"]
    models = list(dict.fromkeys(matrix["model"]))
    if models:
        n = len(models)
        ncols = 2 if n > 1 else 1
        nrows = int(np.ceil(n / ncols))
        tasks = list(dict.fromkeys(matrix["task"]))
        fig, axes = figure(nrows, ncols, size=(5.2 * ncols, 0.9 + 0.42 * len(tasks) * nrows + 1))
        axes = np.atleast_1d(axes).ravel()
        for ax, model in zip(axes, models, strict=False):
            part = matrix[matrix["model"] == model]
            M = part.pivot_table(index="stage", columns="task", values="r2").reindex(
                columns=tasks).to_numpy()
            plot_task_matrix(ContinualResult(tasks, {"r2": M}, [0.0] * len(tasks), None),
                             ax=ax, annotate=len(tasks) <= 8)
            ax.set_title(model)
        for ax in axes[len(models):]:
            ax.set_visible(False)
        _save(fig, section, out, "heatmaps",
              "Stage × task R² (mean over pairs): row i is the model after learning task i, "
              "column j the task scored. Faded cells above the diagonal are tasks not yet "
              "learned. Forgetting shows as colour fading down a column below its diagonal "
              "cell: compare 'none' with replay, and task heads with the shared head.")
    summary = section.tables["summary"]
    fig, axes = figure(1, 2, size=(7.6, 3.2))
    for ax, metric, label in ((axes[0], "mean BWT", "mean BWT(t), NRMSE (higher is better)"),
                              (axes[1], "mean FR", "mean FR(t) (lower is better)")):
        part = summary[summary["metric"] == metric]
        ax.barh(range(len(part)), part["mean"], xerr=part["sd"].fillna(0), capsize=2,
                color=[color(m, i) for i, m in enumerate(part["model"])])
        ax.set_yticks(range(len(part)), part["model"])
        ax.axvline(0, color="0.3", lw=0.8)
        ax.set_xlabel(label)
        ax.invert_yaxis()
    _save(fig, section, out, "bwt_fr",
          "Backward transfer and forgetting ratio per strategy (mean ± sd over pairs, from "
          "the NRMSE matrix). The paper's ordering is no replay (most forgetting), replay "
          "with a shared head, replay with task heads (least).")


def _fig_shift(section, out):
    from ._shift import plot_shift_trend

    points = section.tables["shift"]
    if len(points) < 3:
        return
    fig, ax = figure(size=(5.6, 3.8))
    labels = (list(points["task"]) if len(points) <= 12 else None)
    plot_shift_trend(points["js"].to_numpy(), points["delta_mean"].to_numpy(), labels=labels,
                     ax=ax)
    ax.errorbar(points["js"], points["delta_mean"], yerr=points["delta_sd"].fillna(0),
                fmt="none", ecolor="0.5", lw=0.8, capsize=2)
    ax.set_xlabel("JS distance, train vs test inputs (0–1)")
    ax.set_ylabel("ΔR², prospective − replay")
    _save(fig, section, out, "shift",
          "ΔR² (prospective − replay, mean ± sd over seeds) of every task against the "
          "Jensen–Shannon distance between its training and test inputs, with the least-"
          "squares line. The paper's claim is a rising line: more shift, more benefit.")


def _fig_robustness(section, out):
    from ._robustness import plot_robustness

    fig, axes = figure(1, 2, size=(8.4, 3.4))
    fgsm = section.tables["fgsm_pairs"].rename(columns={"model": "estimator", "pair": "repeat"})
    noise = section.tables["noise_pairs"].rename(columns={"model": "estimator",
                                                          "pair": "repeat"})
    plot_robustness(fgsm, attack=None, ax=axes[0])
    plot_robustness(noise, ax=axes[1])
    for ax in axes:
        for line, band in zip(ax.get_lines(), ax.collections, strict=False):
            model = line.get_label().split(" / ")[0]
            line.set_color(color(model))
            band.set_facecolor(color(model))
            band.set_alpha(0.15)
        ax.legend(fontsize=7)
    axes[0].set_xlabel("FGSM strength τ (× per-feature std)")
    axes[1].set_xlabel("noise level L (noise std / input std)")
    axes[0].set_ylabel("R², mean over tasks")
    axes[1].set_ylabel("R², mean over tasks")
    _save(fig, section, out, "robustness",
          "R² under FGSM attacks (left; dashed: random signs of the same size) and white "
          "Gaussian input noise (right), mean ± sd over pairs. The paper's claim: the "
          "prospective curve stays above replay's at every strength, and the FGSM gap "
          "widens with τ.")


def _fig_probes(section, out):
    table = section.tables["probes"]
    part = table[table["probe"].str.endswith("balanced_accuracy")]
    fig, ax = figure(size=(5.2, 3.2))
    kinds = list(dict.fromkeys(part["probe"]))
    models = list(dict.fromkeys(part["model"]))
    for i, model in enumerate(models):
        rows = part[part["model"] == model].set_index("probe").reindex(kinds)
        x = np.arange(len(kinds)) + (i - (len(models) - 1) / 2) * 0.36
        ax.bar(x, rows["mean"], width=0.34, yerr=rows["sd"].fillna(0), capsize=3,
               color=color(model, i), label=model)
    chance = section.tables["pairs"]["chance_balanced_accuracy"].iloc[0]
    ax.axhline(chance, color="0.3", ls="--", lw=0.9, label=f"chance ({chance:.2f})")
    ax.set_xticks(range(len(kinds)), [k.split(" / ")[0] + " probe" for k in kinds])
    ax.set_ylabel("balanced accuracy (task)")
    ax.set_ylim(0, 1.05)
    fig.legend(loc="outside right upper")
    _save(fig, section, out, "probes",
          "Balanced accuracy of linear and MLP probes classifying the task from the frozen "
          "backbone features (mean ± sd over pairs). The claim: prospective's bars above "
          "replay's for both probes.")


def _fig_lyapunov(section, out):
    table = section.tables["per_task"]
    models = [m for m in ("ground truth", "replay", "prospective") if m in set(table["model"])]
    fig, axes = figure(1, 2, size=(7.2, 3.2))
    rng = np.random.default_rng(0)
    for ax, k in zip(axes, ("lambda_1", "lambda_2"), strict=True):
        for i, model in enumerate(models):
            values = table.loc[table["model"] == model, k].dropna().to_numpy()
            ax.scatter(i + rng.uniform(-0.15, 0.15, values.size), values, s=10, alpha=0.6,
                       color=color(model, i))
            if values.size:
                ax.hlines(np.median(values), i - 0.3, i + 0.3, color="k", lw=1.5)
        ax.set_xticks(range(len(models)), models)
        ax.set_ylabel(f"λ{k[-1]} (1/s)")
        ax.set_xlim(-0.6, len(models) - 0.4)
    _save(fig, section, out, "lyapunov",
          "First and second Lyapunov exponents of every task's held-out trajectory (dots: "
          "tasks × pairs; bars: medians). Lower is more stable; the paper's claim is "
          "prospective below replay. The ground truth shows the recordings' own value.")


def _fig_closed_loop(section, out):
    table = section.tables["closed_loop"]
    part = table[table["score"] == "closed_r2"].reset_index(drop=True)
    opened = table[table["score"] == "open_r2"].set_index("model")
    fig, ax = figure(size=(6.8, 0.9 + 0.32 * len(part)))
    y = np.arange(len(part))
    ax.barh(y, part["mean"], xerr=part["sd"].fillna(0), capsize=2,
            color=[color(m, i) for i, m in enumerate(part["model"])], label="closed loop")
    ax.scatter(opened.reindex(part["model"])["mean"], y, marker="|", s=120, color="k",
               label="open loop")
    ax.set_yticks(y, part["model"])
    ax.invert_yaxis()
    ax.set_xlabel("R² (mean over tasks; bars ± sd over seeds)")
    ax.axvline(0, color="0.3", lw=0.8)
    fig.legend(loc="outside right upper")
    _save(fig, section, out, "closed_loop",
          "Closed-loop R² (bars) and open-loop R² (ticks) per model. Look at the gap "
          "between the two (errors compounding) and whether each prospective variant beats "
          "replay and its matched-noise control.")


_FIGURES = {
    "ablation": _fig_ablation,
    "strategies": lambda s, o: _fig_compare(
        s, o, ["prospective", "replay", "GEM", "PNN", "EWC", "SI", "none"], "strategies",
        "Per-task R² after the last task (mean ± sd over pairs) of prospective rehearsal and "
        "the other strategies at the same rehearsal budget. The paper's claim: the orange "
        "prospective marker highest on every task."),
    "augmentation": lambda s, o: _fig_compare(
        s, o, ["prospective", "Gaussian noise", "matched noise", "replay"], "augmentation",
        "Per-task R² of prospective rehearsal, Gaussian-noise rehearsal and the matched-noise "
        "control (same budget). If prospective is not above the matched-noise control, the "
        "imagined samples help no more than noise of their size."),
    "forgetting": _fig_forgetting,
    "shift": _fig_shift,
    "robustness": _fig_robustness,
    "probes": _fig_probes,
    "lyapunov": _fig_lyapunov,
    "closed_loop": _fig_closed_loop,
    "floor": lambda s, o: _fig_compare(
        s, o, ["prospective", "replay", "joint prospective", "ridge", "random forest", "none"],
        "floor", "Per-task R² of the continual models beside the per-task Ridge and random "
        "forest (the classic floor, trained separately per task on the same windows)."),
}


def overview_figure(result, out):
    """Forest plot of every R² comparison: Δ and its 95 % interval against 0 and +0.005.

    Returns ``{"file", "caption"}`` or None when no R² comparison ran.
    """
    rows = []
    for s in result.sections:
        if s.status != "done" or s.comparisons.empty:
            continue
        for _, c in s.comparisons.iterrows():
            if c["metric"] in ("R²", "closed-loop R²") and c["n"] and np.isfinite(c["mean_diff"]):
                rows.append((f"§{s.number} {s.dataset}: {c['comparison']}", c["mean_diff"],
                             c["ci_low"], c["ci_high"], c["verdict"]))
    if not rows:
        return None
    shades = {"holds": "#1b7e2b", "does not hold": "#b22222", "inconclusive": "#c28a00"}
    with report_style():
        fig, ax = figure(size=(8.6, 0.9 + 0.19 * len(rows)))
        y = np.arange(len(rows))
        for i, (_, mean, low, high, verdict) in enumerate(rows):
            c = shades.get(verdict, "0.5")
            if np.isfinite(low) and np.isfinite(high):
                ax.plot([low, high], [i, i], color=c, lw=1.4)
            ax.plot(mean, i, "o", color=c, ms=4)
        ax.axvline(0.0, color="0.2", lw=0.9)
        ax.axvline(0.005, color="0.2", lw=0.9, ls="--")
        ax.set_yticks(y, [r[0] for r in rows], fontsize=6.5)
        ax.invert_yaxis()
        ax.set_ylim(len(rows) - 0.5, -0.5)
        lows = [r[2] for r in rows if np.isfinite(r[2])] + [r[1] for r in rows]
        highs = [r[3] for r in rows if np.isfinite(r[3])] + [r[1] for r in rows]
        lo, hi = np.percentile(lows, 2), np.percentile(highs, 98)
        pad = 0.05 * (hi - lo or 1.0)
        ax.set_xlim(min(lo, -0.01) - pad, max(hi, 0.01) + pad)
        ax.set_xlabel("Δ R² in the paper's claimed direction (mean and 95 % t-interval over "
                      "pairs)")
        for verdict, c in shades.items():
            ax.plot([], [], "o-", color=c, label=verdict)
        fig.legend(loc="outside right upper")
        file = Path("figures") / "s00_overview.png"
        fig.savefig(Path(out) / file)
    return {"file": file.as_posix(), "caption": (
        "Every comparison measured in R²: the mean difference in the direction the paper "
        "claims (dot) and its 95 % interval (line), coloured by verdict. Solid line: no "
        "difference; dashed: +0.005, the smallest effect worth having. An interval wholly "
        "left of the dashed line means the data exclude a benefit of that size. Intervals "
        "beyond the axis limits are clipped.")}


def add_figures(section, out):
    """Draw a done section's figures into ``out/figures`` (a failure becomes a note).

    Parameters
    ----------
    section : Section
    out : path-like
        The report folder.
    """
    if section.status != "done":
        return
    try:
        with report_style():
            _FIGURES[section.key](section, out)
    except Exception as exc:  # a figure must never stop the report
        section.notes.append(f"Figure not drawn: {type(exc).__name__}: {exc}")


# --------------------------------------------------------------------------- numbers


def _num(value, digits=3):
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "–"
    if isinstance(value, (int, np.integer)):
        return str(value)
    if isinstance(value, (float, np.floating)):
        if value != 0 and (abs(value) < 10 ** -digits or abs(value) >= 1e5):
            return f"{value:.2e}"
        return f"{value:.{digits}f}"
    return str(value)


def _p(value):
    if value is None or not np.isfinite(value):
        return "–"
    return f"{value:.2e}" if value < 1e-3 else f"{value:.3f}"


def _pivot(table, layout):
    """A tidy (row, column, mean, sd) table as strings "mean ± sd"."""
    index, columns = layout["index"], layout["columns"]
    cells = table.assign(cell=[
        _num(m) if not np.isfinite(s if s is not None else np.nan) else f"{_num(m)} ± {_num(s)}"
        for m, s in zip(table["mean"], table["sd"].astype(float), strict=True)])
    wide = cells.pivot(index=index, columns=columns, values="cell")
    wide = wide.reindex(index=list(dict.fromkeys(table[index])),
                        columns=list(dict.fromkeys(table[columns])))
    return wide.fillna("–")


def _comparison_rows(comparisons):
    rows = []
    for _, c in comparisons.iterrows():
        ci = (f"{_num(c['mean_diff'], 4)} [{_num(c['ci_low'], 4)}, {_num(c['ci_high'], 4)}]"
              if c.get("n", 0) else "–")
        rows.append({"comparison": c["comparison"], "metric": c["metric"],
                     "n pairs": _num(c.get("n")),
                     "mean (better / worse)": f"{_num(c.get('mean_better'))} / "
                                              f"{_num(c.get('mean_worse'))}",
                     "Δ (claimed direction) [95 % CI]": ci,
                     "min effect": _num(c.get("min_effect"), 4),
                     "p": _p(c.get("p")), "corrected p (m)": f"{_p(c.get('p_corrected'))} "
                                                             f"({_num(c.get('m'))})",
                     "verdict": c["verdict"]})
    return pd.DataFrame(rows)


def _reach_note(section):
    c = section.comparisons
    if c.empty or "min_p_corrected" not in c:
        return ""
    reach = c["min_p_corrected"].dropna()
    if len(reach) and (reach >= 0.05).all():
        n, m = int(c["n"].max()), int(c["m"].max())
        return (f"With {n} pairs and {m} comparisons the smallest corrected p a Wilcoxon "
                f"test can give is {_p(float(reach.min()))}: 'holds' is out of reach here; "
                f"only 'does not hold' (by the interval) or 'inconclusive' can come out.")
    return ""


# --------------------------------------------------------------------------- HTML

_CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1180px;margin:24px auto;
padding:0 18px;color:#222;line-height:1.45;font-size:14px}
h1{font-size:24px;margin-bottom:4px}h2{font-size:19px;border-bottom:1px solid #ccc;padding-bottom:3px;
margin-top:34px}h3{font-size:16px;margin-top:22px}
table{border-collapse:collapse;margin:8px 0 14px;font-size:12.5px}
th,td{border:1px solid #ddd;padding:3px 7px;text-align:left;vertical-align:top}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
.meta{color:#555}.note{color:#444;font-size:13px}.licence{color:#666;font-size:12.5px}
.v{font-weight:600;padding:1px 6px;border-radius:3px;white-space:nowrap}
.v-holds{background:#d8f0d8;color:#1b5e20}.v-does-not-hold{background:#f8d7d7;color:#8b1a1a}
.v-inconclusive{background:#fdf0c8;color:#6d5200}.v-skipped,.v-failed,.v-not-run{background:#e6e6e6;color:#444}
figure{margin:10px 0 18px}figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:12.5px;color:#444;max-width:900px}
.rule{background:#f7f7f7;border-left:4px solid #888;padding:8px 12px}
"""


def _e(text):
    return html.escape(str(text))


def _verdict_html(verdict):
    cls = "v-" + str(verdict).replace(" ", "-")
    return f'<span class="v {cls}">{_e(verdict)}</span>'


def _table_html(frame, verdict_column=None, index=False):
    frame = frame.reset_index() if index else frame
    head = "".join(f"<th>{_e(c)}</th>" for c in frame.columns)
    body = []
    for row in frame.itertuples(index=False):
        cells = []
        for column, value in zip(frame.columns, row, strict=True):
            if column == verdict_column:
                cells.append(f"<td>{_verdict_html(value)}</td>")
            elif isinstance(value, (float, np.floating, int, np.integer)) and not isinstance(
                    value, bool):
                cells.append(f'<td class="num">{_e(_num(value))}</td>')
            else:
                cells.append(f"<td>{_e(value)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _md_inline(text):
    """The small Markdown the notes use (**bold**) as HTML."""
    parts = _e(text).split("**")
    return "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))


def _image_html(out, fig):
    path = Path(out) / fig["file"]
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img alt="{_e(fig["caption"][:80])}" src="data:image/png;base64,{data}">'
            f"<figcaption>{_e(fig['caption'])}</figcaption></figure>")


def _shown_tables(section):
    """(name, frame) of the tables the report prints (the rest is in results.json)."""
    for name, table in section.tables.items():
        if name in section.layouts:
            yield name, _pivot(table, section.layouts[name]), True
        elif len(table) <= 30 and not name.endswith("pairs") and name not in (
                "per_task", "r2_matrix"):
            yield name, table, False


_TABLE_TITLES = {
    "r2_per_task": "R² per task after the last task (mean ± sd over pairs)",
    "bwt": "BWT(t) per stage, NRMSE (mean ± sd over pairs)",
    "fr": "FR(t) per task (mean ± sd over pairs)", "summary": "Mean BWT and FR per strategy",
    "shift": "JS distance and ΔR² per task", "slopes": "Slope of ΔR² on JS distance, per seed",
    "trend": "Trend over the task means", "fgsm": "R² under FGSM (mean ± sd over pairs)",
    "noise": "R² under Gaussian input noise (mean ± sd over pairs)",
    "probes": "Probe scores (mean ± sd over pairs)",
    "exponents": "Lyapunov exponents, median over tasks (mean ± sd over pairs)",
    "closed_loop": "Closed-loop study (mean ± sd over seeds)",
}


def _summary_frame(result):
    rows = []
    for s in result.sections:
        rows.append({"§": s.number, "claim": s.title, "paper": s.paper_ref,
                     "dataset": s.dataset, "verdict": s.verdict or s.status,
                     "comparisons": s.summary_line() if s.status == "done" else s.reason})
    return pd.DataFrame(rows)


def _all_comparisons(result):
    rows = []
    for s in result.sections:
        if s.status != "done":
            continue
        for _, c in s.comparisons.iterrows():
            rows.append({"§": s.number, "dataset": s.dataset, "comparison": c["comparison"],
                         "effect (Δ, claimed direction)": _num(c["mean_diff"], 4),
                         "95 % CI": f"[{_num(c['ci_low'], 4)}, {_num(c['ci_high'], 4)}]",
                         "corrected p": _p(c["p_corrected"]), "n": _num(c["n"]),
                         "verdict": c["verdict"]})
    return pd.DataFrame(rows)


def _provenance_rows(result):
    p = result.provenance
    load = p.get("load_average", {}).get("during", {})
    est = p.get("full_estimate") or {}
    rows = [("command", p.get("command")), ("date (UTC)", p.get("date")),
            ("code revision", p.get("code_revision")),
            ("wall time", f"{p.get('wall_seconds', 0):.0f} s"),
            ("CPU time of the runs", (
                f"{p['run_cpu_seconds']:.0f} CPU-seconds over the runs (their wall seconds "
                f"add up to {p.get('run_wall_seconds', float('nan')):.0f}); on an idle machine "
                f"with {p.get('jobs') or 1} cores the runs would take about "
                f"{p['run_cpu_seconds'] / max(1, p.get('jobs') or 1):.0f} s")
             if p.get("run_cpu_seconds") is not None else "not recorded"),
            ("machine", f"{p.get('processor')}, {p.get('cpu_count')} cores, {p.get('platform')}"),
            ("parallel runs", f"{p.get('jobs')} ({p.get('threads_per_run')})"
             + (f", Dask scheduler {p['scheduler']}" if p.get("scheduler") else "")),
            ("load average during the run",
             f"mean {load.get('mean', float('nan')):.2f}, max {load.get('max', float('nan')):.2f} "
             f"({p.get('load_average', {}).get('note', '')})" if load else "not available"),
            ("Python", p.get("python")),
            ("packages", ", ".join(f"{k} {v}" for k, v in p.get("packages", {}).items() if v)),
            ("verdict reached (s after the start)", ", ".join(
                f"{k} {v:.0f}" for k, v in p.get("section_seconds", {}).items())),
            ("wall seconds of each claim's own runs, summed over runs", ", ".join(
                f"{k} {v:.0f}" for k, v in p.get("claim_run_seconds", {}).items())),
            ("CPU seconds of each claim's own runs", ", ".join(
                f"{k} {v:.0f}" for k, v in p.get("claim_run_cpu_seconds", {}).items())
             or "not recorded")]
    if est:
        rows.append(("estimated --full", f"{est['wall_seconds'] / 3600:.1f} h with "
                     f"{est['jobs']} parallel runs ({est['core_seconds'] / 3600:.1f} core-hours)"
                     f": {est['method']}"))
    return pd.DataFrame(rows, columns=["item", "value"])


def _config_text(result):
    c = result.config
    defaults = c.get("defaults", {})
    epochs = (f"max_epochs {c['max_epochs']} per task (the default is "
              f"{defaults.get('max_epochs')})" if c.get("max_epochs") else
              f"the estimators' default budget (max_epochs {defaults.get('max_epochs')})")
    dyn = (f", dynamics_epochs {c['dynamics_epochs']}" if c.get("dynamics_epochs") else "")
    step = (f"; one sample in {c['step']} of each task kept (the rate divided by {c['step']})"
            if c.get("step", 1) > 1 else "")
    tasks = f"; first {c['max_tasks']} tasks only" if c.get("max_tasks") else ""
    mode = c["mode"] + (f" (test preset '{c['preset']}')" if c.get("preset") else "")
    reduced = (f" <b>Reduced budget:</b> every network here trained for "
               f"{c['max_epochs']} epoch(s) per task instead of {defaults.get('max_epochs')}, "
               f"so the verdicts describe under-trained models: read them as a check that "
               f"every claim can be tested end to end and of the direction of the effects, "
               f"not as a test of the paper (that is --full, with 10 seeds and the default "
               f"budgets)." if c.get("max_epochs") else "")
    return (f"Mode <b>{_e(mode)}</b>: seeds {_e(', '.join(map(str, c['seeds'])))}; "
            f"{_e(epochs + dyn + step + tasks)}; every other parameter at the estimators' "
            f"defaults. Noise levels {_e(c['noise_levels'])}, FGSM τ {_e(c['fgsm_taus'])}, "
            f"{c['n_repeats']} noise draws, {c['probe_cv']} probe folds.{reduced}")


def render_html(result, out):
    """The self-contained HTML report (figures embedded, no scripts).

    Parameters
    ----------
    result : ReproduceResult
    out : path-like
        The report folder holding ``figures/``.

    Returns
    -------
    html : str
    """
    from ._reproduce import CLAIMS, NOT_TESTED, VERDICT_RULE

    p = result.provenance
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{_e(TITLE)}"
             f"</title><style>{_CSS}</style></head><body>", f"<h1>{_e(TITLE)}</h1>",
             f"<p class='meta'>skprospective reproduce — {_e(p.get('date'))} — code "
             f"{_e(p.get('code_revision'))} — wall time {p.get('wall_seconds', 0):.0f} s</p>",
             "<p>Every claim of Dey et al., <i>Continual Learning from Simulated Interactions "
             "via Multitask Prospective Rehearsal for Bionic Limb Behavior Modeling</i>, TMLR "
             "2025, tested on real gait data with the estimators of skprospective, over "
             "seeds, each with the paper's figure or table number.</p>",
             f"<p class='note'>{_config_text(result)}</p>",
             "<h2>Verdicts</h2>", _table_html(_summary_frame(result), "verdict"),
             _image_html(out, result.overview) if result.overview else "",
             f"<div class='rule'><b>Verdict rule.</b> {_md_inline(VERDICT_RULE)}</div>",
             "<h2>Every comparison</h2>", _table_html(_all_comparisons(result), "verdict"),
             "<h2>Datasets</h2>"]
    for d in result.datasets:
        size = (f"; {len(d.get('streams', []))} stream(s), tasks {', '.join(d['tasks'])}; "
                f"{d['n_train']} training / {d['n_test']} test samples, {d['n_features']} "
                f"inputs" if d.get("n_train") else "")
        parts.append(f"<p><b>{_e(d['name'])}</b> — {_e(d['title'])}{_e(size)}.<br>"
                     f"<span class='licence'>Licence: {_e(d['licence'])}</span><br>"
                     f"{_verdict_html('used' if d['status'] == 'used' else 'skipped')}"
                     + ("" if d["status"] == "used" else f" {_e(d['reason'])}") + "</p>")
    for claim in CLAIMS:
        sections = [s for s in result.sections if s.number == claim.number]
        parts.append(f"<h2 id='claim-{claim.number}'>{claim.number}. {_e(claim.title)} "
                     f"<span class='meta'>({_e(claim.paper_ref)})</span></h2>")
        parts.append(f"<p><b>What the paper reports.</b> {_e(claim.paper_says)}</p>")
        for s in sections:
            parts.append(f"<h3 id='{s.anchor}'>{_e(s.dataset_title or s.dataset)}</h3>")
            if s.licence:
                parts.append(f"<p class='licence'>Licence: {_e(s.licence)}</p>")
            parts.append(f"<p><b>Verdict:</b> {_verdict_html(s.verdict or s.status)} "
                         f"{_e(s.summary_line())}" + (
                             f" — reached {s.seconds:.0f} s after the start" if s.seconds
                             else "") + "</p>")
            if s.status != "done":
                continue
            parts.append(f"<p class='note'>Pairs: {_e(s.pair_unit)}. Wilcoxon signed-rank, "
                         f"Bonferroni over this section's {len(s.comparisons)} "
                         f"comparison(s).</p>")
            parts.append(_table_html(_comparison_rows(s.comparisons), "verdict"))
            reach = _reach_note(s)
            if reach:
                parts.append(f"<p class='note'>{_e(reach)}</p>")
            for name, table, pivoted in _shown_tables(s):
                parts.append(f"<p><b>{_e(_TABLE_TITLES.get(name, name))}</b></p>")
                parts.append(_table_html(table, index=pivoted))
            for fig in s.figures:
                parts.append(_image_html(out, fig))
            for note in s.notes:
                parts.append(f"<p class='note'>{_md_inline(note)}</p>")
    failed = result.runs[result.runs["status"] == "failed"] if len(result.runs) else result.runs
    parts.append("<h2>Failed runs</h2>")
    parts.append(_table_html(failed[["kind", "dataset", "stream", "model", "seed", "error"]])
                 if len(failed) else "<p>None: every run finished.</p>")
    parts.append("<h2>What this report does not test</h2><ul>"
                 + "".join(f"<li>{_e(t)}</li>" for t in NOT_TESTED) + "</ul>")
    parts.append("<h2>Provenance</h2>" + _table_html(_provenance_rows(result)))
    parts.append("<p class='note'>All numbers, per run and per pair, are in "
                 "<code>results.json</code> beside this file; every figure is also a PNG in "
                 "<code>figures/</code>.</p></body></html>")
    return "\n".join(parts)


# --------------------------------------------------------------------------- Markdown


def _md_table(frame, index=False):
    frame = frame.reset_index() if index else frame
    cols = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(
            (_num(v) if isinstance(v, (float, np.floating)) else str(v)).replace("|", "\\|")
            for v in row) + " |")
    return "\n".join(lines)


def render_markdown(result):
    """The report as Markdown (figures linked from ``figures/``).

    Parameters
    ----------
    result : ReproduceResult

    Returns
    -------
    markdown : str
    """
    from ._reproduce import CLAIMS, NOT_TESTED, VERDICT_RULE

    p = result.provenance
    config = _config_text(result).replace("<b>", "**").replace("</b>", "**")
    lines = [f"# {TITLE}", "",
             f"skprospective reproduce — {p.get('date')} — code {p.get('code_revision')} — "
             f"wall time {p.get('wall_seconds', 0):.0f} s", "", html.unescape(config), "",
             "## Verdicts", "", _md_table(_summary_frame(result)), ""]
    if result.overview:
        lines += [f"![overview]({result.overview['file']})", "",
                  f"*{result.overview['caption']}*", ""]
    lines += [f"**Verdict rule.** {VERDICT_RULE}", "", "## Every comparison", "",
             _md_table(_all_comparisons(result)), "", "## Datasets", ""]
    for d in result.datasets:
        status = "used" if d["status"] == "used" else f"skipped: {d['reason']}"
        lines += [f"- **{d['name']}** — {d['title']}. Licence: {d['licence']}. *{status}*"]
    for claim in CLAIMS:
        lines += ["", f"## {claim.number}. {claim.title} ({claim.paper_ref})", "",
                  f"**What the paper reports.** {claim.paper_says}"]
        for s in (s for s in result.sections if s.number == claim.number):
            lines += ["", f"### {s.dataset_title or s.dataset}", ""]
            if s.licence:
                lines += [f"Licence: {s.licence}", ""]
            lines += [f"**Verdict: {s.verdict or s.status}** — {s.summary_line()}"]
            if s.status != "done":
                continue
            lines += ["", f"Pairs: {s.pair_unit}. Wilcoxon signed-rank, Bonferroni over this "
                          f"section's {len(s.comparisons)} comparison(s).", "",
                      _md_table(_comparison_rows(s.comparisons))]
            reach = _reach_note(s)
            if reach:
                lines += ["", reach]
            for name, table, pivoted in _shown_tables(s):
                lines += ["", f"**{_TABLE_TITLES.get(name, name)}**", "",
                          _md_table(table, index=pivoted)]
            for fig in s.figures:
                lines += ["", f"![{fig['caption'][:60]}]({fig['file']})", "",
                          f"*{fig['caption']}*"]
            lines += [""] + [f"> {note}" for note in s.notes]
    failed = result.runs[result.runs["status"] == "failed"] if len(result.runs) else result.runs
    lines += ["", "## Failed runs", "",
              _md_table(failed[["kind", "dataset", "stream", "model", "seed", "error"]])
              if len(failed) else "None: every run finished.",
              "", "## What this report does not test", ""] + [f"- {t}" for t in NOT_TESTED]
    lines += ["", "## Provenance", "", _md_table(_provenance_rows(result)), ""]
    return "\n".join(lines)


def write_report(result, out):
    """Write ``report.html``, ``report.md`` and ``results.json`` into ``out``.

    Parameters
    ----------
    result : ReproduceResult
    out : path-like

    Returns
    -------
    paths : dict of str to pathlib.Path
    """
    out = Path(out)
    try:
        result.overview = overview_figure(result, out)
    except Exception:  # the overview is a convenience; its failure must not stop the report
        result.overview = None
    paths = {"html": out / "report.html", "markdown": out / "report.md",
             "json": out / "results.json"}
    paths["json"].write_text(json.dumps(result.to_dict(), indent=1, allow_nan=False))
    paths["html"].write_text(render_html(result, out), encoding="utf-8")
    paths["markdown"].write_text(render_markdown(result), encoding="utf-8")
    return paths

