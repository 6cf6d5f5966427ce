"""Closed-loop benchmark: which rehearsal keeps the device's own feedback loop stable?

``skprospective.evaluation.closed_loop_study`` trains every model task by task on the
bundled OpenCap activities (right ankle of a transtibial prosthesis; walking, sit-to-stand,
squat, drop jump; the last trial of each task held out) with device-side sensors in two
scenarios (``full``: the residual body plus the prosthetic foot IMU; ``onboard``: only what
the prosthesis carries), and scores it open loop and closed loop (40-step rollouts at
50 Hz in which every prediction drives the next input) on the nominal plant and on a
mismatched one (``MismatchedPlant``: 10 % gain error, a 2° mounting offset, sensor noise,
one extra sample of delay, a 30 ms actuator lag) that the imagination never saw.

Models: ``none``, ``replay``, and prospective rehearsal imagining through the known
kinematics (``kinematic``), through a coupling learned from the first task's recording with
only the device channels declared (``structured``, ``StructuredCoupling``), through the
paper's learned dynamics model (``g``) or its variants (``g-rollout``: a rollout loss over
the horizon; ``g-ensemble``: an ensemble whose rollouts stop where its members disagree),
at horizon 10 (``--horizons 1,10`` adds the paper's H = 1), each beside its matched-noise
control. Paired Wilcoxon signed-rank tests over seeds, Bonferroni-corrected within each
family (closed-loop R², the primary metric; closed-loop RMSE).

Each configuration (budget, couplings, sensing) is kept as its own run in
``results.json``: a run replaces only the entry of its configuration, and ``results.md``
shows every recorded run.

- the default configuration, ``--budget reduced`` with couplings ``kinematic,structured``
  and both sensing scenarios (``max_epochs=2``, 10 seeds; 193 s recorded alone on 2 cores);
- ``--couplings g,g-rollout,g-ensemble``: the learned dynamics models, a run of their own
  (the costliest couplings, kept out of the default configuration for its time);
- ``--budget default``: the estimators' default budget;
- ``--first-seed 10 --primary "onboard, nominal: prospective structured"``: a replication
  on fresh seeds that also tests the named comparisons as a family of their own
  (Bonferroni over those alone; several texts separated by ``;``): a confirmatory test of
  hypotheses an earlier run raised.

Run: ``python benchmarks/closed_loop/run.py [--budget reduced|default] [--seeds 10]
[--first-seed 0] [--jobs 2] [--horizons 10] [--couplings kinematic,structured]
[--sensing onboard,full] [--primary TEXT]`` (``--report-only`` re-renders from
results.json). Writes ``results.json``, ``results.md`` and
``closed_loop_error.png`` (a default-budget run's curves once one is recorded).
"""

import argparse
import itertools
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from skprospective._provenance import code_revision
from skprospective.evaluation import closed_loop_models, closed_loop_study, compare_many

HERE = Path(__file__).resolve().parent
SENSING = ("onboard", "full")
PLANTS = ("nominal", "mismatched")
#: Estimator budget per --budget (None: the estimators' defaults).
BUDGETS = {"reduced": 2, "default": None}
#: The default configuration's couplings; the learned g family runs separately.
COUPLINGS = "kinematic,structured"


def run_key(budget, couplings, sensing, seeds=range(10)):
    """The results.json key of a configuration: its budget, plus what differs from the
    default configuration."""
    key = budget
    if couplings != COUPLINGS:
        key += f", couplings {couplings}"
    if tuple(sensing) != SENSING:
        key += f", sensing {','.join(sensing)}"
    if list(seeds) != list(range(10)):
        key += f", seeds {seeds[0]}-{seeds[-1]}"
    return key


def per_seed(frame):
    """Mean over the held-out tasks, per (sensing, plant, model, seed)."""
    metrics = ["open_r2", "closed_r2", "closed_rmse", "divergence_steps", "train_seconds",
               "angle_gain", "imagines"]
    frame = frame.reindex(columns=[*frame.columns.drop(metrics, errors="ignore"), *metrics])
    return frame.groupby(["sensing", "plant", "model", "seed"])[metrics].mean().reset_index()


def prospective_models(frame):
    return [m for m in dict.fromkeys(frame["model"]) if m.startswith("prospective")]


def comparisons(seeds, metric, primary=()):
    """Each prospective variant vs replay and vs its matched-noise control, per scenario
    (only the comparisons whose name contains one of ``primary``, when given)."""
    pairs = {}
    for sensing in SENSING:
        for plant in PLANTS:
            part = seeds[(seeds["sensing"] == sensing) & (seeds["plant"] == plant)]
            if part.empty:
                continue
            values = part.pivot(index="seed", columns="model", values=metric)
            for model in prospective_models(part):
                for other in ("replay", model.replace("prospective", "matched noise")):
                    if other in values:
                        name = f"{sensing}, {plant}: {model} vs {other}"
                        if not primary or any(text in name for text in primary):
                            pairs[name] = (values[model].to_numpy(), values[other].to_numpy())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's notes on ties and exact p-values
        table = compare_many(pairs)
    sign = -1 if metric.endswith("rmse") else 1  # lower RMSE is better
    table["mean_difference"] = [float(np.mean(np.subtract(*pairs[k]))) for k in table.index]
    table["wins"] = [int(np.sum(sign * np.subtract(*pairs[k]) > 0)) for k in table.index]
    return table


def plot(frame, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = pd.DataFrame(frame.attrs["curves"])
    models = list(dict.fromkeys(frame["model"]))
    sensings = [s for s in SENSING if s in set(frame["sensing"])]
    fig, axes = plt.subplots(len(PLANTS), len(sensings), figsize=(6 * len(sensings), 8),
                             squeeze=False)
    palette = iter(plt.cm.tab10.colors)
    colours = {"none": "0.6", "replay": "k"}
    for m in models:
        if m.startswith("prospective"):
            colours[m] = colours[m.replace("prospective", "matched noise")] = next(palette)
    for i, plant in enumerate(PLANTS):
        for j, sensing in enumerate(sensings):
            ax = axes[i, j]
            part = curves[(curves["sensing"] == sensing) & (curves["plant"] == plant)]
            for m in models:
                rows = part[part["model"] == m]
                if rows.empty:
                    continue
                mean = np.mean(np.stack(rows["closed"].to_numpy()), axis=0)
                ax.plot(mean, color=colours.get(m, "C0"),
                        linestyle="--" if m.startswith("matched") else "-", label=m)
            replay = part[part["model"] == "replay"]
            if not replay.empty:
                ax.plot(np.mean(np.stack(replay["open"].to_numpy()), axis=0), color="k",
                        linestyle=":", label="replay, open loop")
            ax.set_title(f"{sensing} sensors, {plant} plant")
            ax.set_xlabel(f"rollout step ({frame.attrs['setup']['rate_hz']} Hz)")
            ax.set_ylabel("closed-loop RMSE (deg)")
            ax.grid(alpha=0.3)
    axes[0, -1].legend(fontsize=7, loc="upper left")
    fig.suptitle("Closed-loop error against rollout step, mean over tasks and seeds:\n"
                 "a curve that stays low kept the loop stable")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def load_runs(path):
    """Recorded runs by configuration key (see ``run_key``)."""
    return json.loads(path.read_text())["runs"] if path.is_file() else {}


def render_run(run, key):
    seeds = pd.DataFrame(run["per_seed"])
    meta = run["meta"]
    n = seeds["seed"].nunique()
    fmt = lambda v: f"{np.mean(v):.3f} ± {np.std(v, ddof=1):.3f}"  # noqa: E731
    params = meta["setup"]["estimator_params"]
    lines = [f"## Run: {key}", "",
             f"Code {meta['revision']}, {meta['date']}, {n} seeds, {meta['seconds']:.0f} s on "
             f"{meta['jobs']} processes ({meta['machine']}); sensing: "
             f"{', '.join(meta.get('sensing', SENSING))}. Estimator parameters: the "
             f"defaults{', with ' + str(params) if params else ''}. Mean ± sd over seeds of "
             "the per-task means over the 4 held-out trials. Closed loop: "
             f"{meta['setup']['horizon']}-step rollouts at {meta['setup']['rate_hz']} Hz, "
             "commands clamped to the ankle's range of motion; divergence: first step with "
             "|error| > 0.5 sd of the trial's target. Mismatched plant: "
             f"{meta['setup']['mismatch']}. Angle gain: how strongly the imagination's next "
             "sample responds to the command (RMS over the features, per sd of the angle, on "
             "the training transitions; the kinematic coupling's is the true one); imagines: "
             "share of tasks whose imagination responds to the command and so imagines "
             "(`imagine_if='responds'`).", ""]
    for sensing in SENSING:
        for plant in PLANTS:
            part = seeds[(seeds["sensing"] == sensing) & (seeds["plant"] == plant)]
            if part.empty:
                continue
            replay_time = part.loc[part["model"] == "replay", "train_seconds"].mean()
            lines += [f"### {sensing} sensors, {plant} plant", "",
                      "| model | open-loop R² | closed-loop R² | closed-loop RMSE (deg) | "
                      "divergence steps | angle gain | imagines | training time vs replay |",
                      "|---|---|---|---|---|---|---|---|"]
            for model in [m for m in meta["setup"]["models"] if m in set(part["model"])]:
                r = part[part["model"] == model]
                gain, imagines = r["angle_gain"], r["imagines"]
                lines.append(
                    f"| {model} | {fmt(r['open_r2'])} | {fmt(r['closed_r2'])} | "
                    f"{fmt(r['closed_rmse'])} | {fmt(r['divergence_steps'])} | "
                    f"{'' if gain.isna().all() else f'{gain.mean():.3f}'} | "
                    f"{'' if imagines.isna().all() else f'{imagines.mean():.2f}'} | "
                    f"{r['train_seconds'].mean() / replay_time:.2f}x |")
            lines.append("")
    # (results key, heading, intro): the confirmatory family first when there is one.
    families = [("comparisons", "Wilcoxon", "")]
    if run.get("primary"):
        families.insert(0, ("primary", "Confirmatory Wilcoxon",
                            "Confirmatory: the comparisons named by `--primary "
                            f"{'; '.join(meta['primary'])}`, a family of their own. "))
    metrics = (("closed_r2", "closed-loop R²", "positive"),
               ("closed_rmse", "closed-loop RMSE (deg)", "negative"))
    for (family, title, intro), (metric, label, better) in itertools.product(families,
                                                                                metrics):
        table = pd.DataFrame(run[family][metric]).T
        lines += [f"### {title} signed-rank tests on {label}, paired by seed", "",
                  f"{intro}Two-sided, Bonferroni-corrected over the {len(table)} comparisons "
                  f"of this table. Difference = first minus second ({better}: the prospective "
                  f"variant is better); wins = seeds (of {n}) in which the prospective variant "
                  "is better.", "",
                  "| comparison | mean diff | median diff | wins | p | p corrected | |",
                  "|---|---|---|---|---|---|---|"]
        for name, row in table.iterrows():
            lines.append(f"| {name} | {float(row['mean_difference']):+.3f} | "
                         f"{float(row['median_difference']):+.3f} | {int(row['wins'])} | "
                         f"{float(row['pvalue']):.4f} | {float(row['pvalue_corrected']):.4f} | "
                         f"{row['stars']} |")
        lines.append("")
    return lines


def budget_of(key):
    """The budget a ``run_key`` starts with."""
    return key.split(",")[0]


def ordered(runs):
    """Run keys by budget (reduced first), the default configuration first within one."""
    def rank(key):
        budget = budget_of(key)
        return (list(BUDGETS).index(budget) if budget in BUDGETS else len(BUDGETS),
                key != budget, key)
    return sorted(runs, key=rank)


def figure_key(runs):
    """The run the figure shows: the first default-budget run with onboard sensing (where
    the couplings matter), else the first default-budget run, else the first run."""
    order = ordered(runs)
    default = [k for k in order if budget_of(k) == "default"]
    return next((k for k in default if "onboard" in runs[k]["meta"]["sensing"]),
                default[0] if default else order[0])


def render(runs):
    shown, order = figure_key(runs), ordered(runs)
    lines = ["# Closed-loop benchmark: results", "",
             "Generated by `python benchmarks/closed_loop/run.py [--budget B] [--couplings C] "
             "[--sensing S]`; one section per recorded configuration. Interpretation: "
             "`README.md`.", ""]
    for key in order:
        lines += render_run(runs[key], key)
    sensing = ", ".join(runs[shown]["meta"].get("sensing", SENSING))
    lines += ["![closed-loop error by step](closed_loop_error.png)", "",
              f"Closed-loop error by rollout step: the run \"{shown}\" ({sensing} sensing).",
              ""]
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", choices=tuple(BUDGETS), default="reduced",
                        help="reduced: max_epochs=2, about 3 min (default); default: the "
                             "estimators' default budget (about 1 h per sensing scenario)")
    parser.add_argument("--seeds", type=int, default=10, help="number of seeds (default 10)")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="the first seed (default 0: seeds 0..N-1)")
    parser.add_argument("--primary", default="",
                        help="semicolon-separated texts naming the comparisons of a "
                             "confirmatory family, e.g. 'onboard, nominal: prospective "
                             "structured'")
    parser.add_argument("--jobs", type=int, default=2, help="parallel jobs (default 2)")
    parser.add_argument("--horizons", default="10",
                        help="comma-separated imagination horizons (default 10)")
    parser.add_argument("--couplings", default=COUPLINGS,
                        help="comma-separated imagination couplings (kinematic, structured, "
                             f"g, g-rollout, g-ensemble; default {COUPLINGS})")
    parser.add_argument("--sensing", default=",".join(SENSING),
                        help="comma-separated sensing scenarios (default: onboard,full)")
    parser.add_argument("--out", type=Path, default=HERE, help="folder for the results")
    parser.add_argument("--report-only", action="store_true",
                        help="re-render results.md from results.json")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = load_runs(args.out / "results.json")
    if args.report_only:
        if not runs:
            parser.error(f"no results.json in {args.out}")
    else:
        start = time.perf_counter()
        sensing = tuple(args.sensing.split(","))
        if not set(sensing) <= set(SENSING):
            parser.error(f"--sensing: choose from {', '.join(SENSING)}, got {args.sensing}")
        try:
            models = closed_loop_models(tuple(int(h) for h in args.horizons.split(",")),
                                        tuple(args.couplings.split(",")))
        except ValueError as error:
            parser.error(str(error))
        seed_range = range(args.first_seed, args.first_seed + args.seeds)
        primary = tuple(t.strip() for t in args.primary.split(";") if t.strip())
        frame = closed_loop_study(seeds=seed_range, sensing=sensing, models=models,
                                  max_epochs=BUDGETS[args.budget], n_jobs=args.jobs)
        seeds = per_seed(frame)
        key = run_key(args.budget, args.couplings, sensing, seed_range)
        runs[key] = {
            "meta": {"revision": code_revision(), "date": time.strftime("%Y-%m-%d"),
                     "seconds": time.perf_counter() - start, "jobs": args.jobs,
                     "sensing": list(sensing), "couplings": args.couplings,
                     "seeds": list(seed_range), "primary": list(primary),
                     "machine": f"{os.cpu_count()} cores, {platform.machine()}",
                     "setup": frame.attrs["setup"]},
            "per_seed": seeds.to_dict(orient="records"),
            "per_task": frame.to_dict(orient="records"),
            "comparisons": {m: comparisons(seeds, m).to_dict(orient="index")
                            for m in ("closed_r2", "closed_rmse")},
            **({"primary": {m: comparisons(seeds, m, primary).to_dict(orient="index")
                            for m in ("closed_r2", "closed_rmse")}} if primary else {}),
        }
        if figure_key(runs) == key:
            plot(frame, args.out / "closed_loop_error.png")
        (args.out / "results.json").write_text(json.dumps({"runs": runs}, indent=1) + "\n")
    text = render(runs)
    (args.out / "results.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
