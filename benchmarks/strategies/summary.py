"""Cross-run summary of the strategy benchmark: every setting side by side, no training.

Reads the ``results.json`` files that ``run.py`` wrote (and the Avalanche runs that
``avalanche_anchor.py`` wrote under ``timing/``) and writes ``summary.md``, so the tables in
``README.md`` are generated from recorded numbers rather than copied by hand. A run that is
missing is shown as "–". ``rerun_all.sh`` lists the commands that produce every input.

    python benchmarks/strategies/summary.py
"""

import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent

# The issue's Avalanche numbers (issue 4), recorded before this project measured Avalanche
# itself; kept as given.
AVALANCHE_ISSUE = {
    "replay": (0.976, 0.962), "gem": (0.960, None), "ewc": (0.892, None), "none": (0.767, None),
}
AVALANCHE_NAMES = {
    "none": "Naive", "replay": "Replay (mem_size=3000)", "gem": "GEM (patterns_per_exp=600)",
    "ewc": "EWC (lambda=10, separate)",
}
STRATEGIES = ["none", "ewc", "si", "pnn", "gem", "replay", "noise", "prospective"]


def load(relative):
    path = HERE / relative
    return json.loads(path.read_text()) if path.exists() else None


def fmt(value, digits=3):
    if value is None:
        return "–"
    if isinstance(value, float) and math.isnan(value):
        return "NaN"
    return f"{value:.{digits}f}"


def table(rows, columns):
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def record(run, name, sensitivity=None):
    """One strategy's record of a run, or of one of its sensitivity settings."""
    if run is None:
        return None
    return run["sensitivity"].get(sensitivity) if sensitivity else run["strategies"].get(name)


def score(rec):
    """'mean / worst' of a record; a diverged record says where."""
    if rec is None:
        return "–"
    if "diverged" in rec:
        return "diverged (`TrainingDivergedError`)"
    return f"{fmt(rec['mean_r2'])} / {fmt(rec['worst_r2'])}"


def mean_score(recs):
    """'**mean** / worst' averaged over seeds; "–" unless every seed finished."""
    if not recs or any(r is None or "diverged" in r for r in recs):
        return "–"
    mean = sum(r["mean_r2"] for r in recs) / len(recs)
    worst = sum(r["worst_r2"] for r in recs) / len(recs)
    return f"**{fmt(mean)}** / {fmt(worst)}"


def revision(run):
    return run["machine"]["revision"] if run else "–"


def shared_head_table():
    """Shared head, Adam, whole-task pool, seeds 0-2: the model Avalanche trains."""
    seeds = [load("adam_shared_head/results.json"), load("adam_shared_head/seed1/results.json"),
             load("adam_shared_head/seed2/results.json")]
    pnn_seeds = [load("adam_all_pool/results.json"), load("adam_all_pool/seed1/results.json"),
                 load("adam_all_pool/seed2/results.json")]
    avalanche = load("timing/avalanche_round1.json")
    avalanche_adam = [load(f"avalanche_adam/seed{i}.json") for i in range(3)]
    # Seed 0 ran the defaults plus sensitivity settings; seeds 1-2 ran the weights of 1000
    # as their headline EWC/SI, so seed 0's come from its sensitivity runs.
    rows_spec = [
        ("replay (3000)", "replay", [("replay", None)] * 3, seeds),
        ("GEM", "gem", [("gem", None)] * 3, seeds),
        ("EWC λ=1000 (Avalanche's λ=10 converted)", "ewc",
         [("ewc", "ewc λ=1000"), ("ewc", None), ("ewc", None)], seeds),
        ("none", "none", [("none", None)] * 3, seeds),
        ("SI c=1000", None, [("si", "si c=1000"), ("si", None), ("si", None)], seeds),
        ("noise", None, [("noise", None)] * 3, seeds),
        ("prospective", None, [("prospective", None)] * 3, seeds),
        ("PNN (`head=\"task\"`, which it needs)", None, [("pnn", None)] * 3, pnn_seeds),
    ]
    rows = []
    for label, peer, picks, runs in rows_spec:
        recs = [record(run, name, sens) for run, (name, sens) in zip(runs, picks)]
        cells = [score(r) for r in recs]
        cells.append(mean_score(recs))
        issue = AVALANCHE_ISSUE.get(peer)
        cells.append(f"{fmt(issue[0])} / {fmt(issue[1])}" if issue else "–")
        measured = avalanche and peer and avalanche["results"].get(AVALANCHE_NAMES[peer])
        cells.append(f"{fmt(measured['mean_r2'])} / {fmt(measured['worst_r2'])}"
                     if measured else "–")
        cells.append(mean_score([run and run["results"].get(AVALANCHE_NAMES[peer])
                                 for run in avalanche_adam]) if peer else "–")
        rows.append([label, *cells])
    header = ["strategy", "seed 0", "seed 1", "seed 2", "mean over seeds",
              "Avalanche (issue)", "Avalanche re-measured, SGD, seed 0",
              "Avalanche, Adam lr 1e-3, mean over seeds 0–2"]
    revs = sorted({revision(r) for r in seeds + pnn_seeds})
    return table(rows, header), revs


def settings_table():
    """Seed 0, every setting that was run, each strategy at its run's headline parameters."""
    runs = [
        ("SGD 1e-3, task heads, validation pool (the issue's setting, defaults)",
         load("results.json")),
        ("Adam 1e-3, task heads, validation pool (the estimator's defaults)",
         load("adam/results.json")),
        ("Adam, task heads, whole-task pool", load("adam_all_pool/results.json")),
        ("Adam, shared head, whole-task pool", load("adam_shared_head/results.json")),
        ("SGD 1e-3, shared head, whole-task pool", load("timing/ours_round1/results.json")),
        ("SGD 1e-3, shared head, whole-task pool, EWC λ=1000",
         load("timing/ours_ewc_round1/results.json")),
        ("SGD lr 1e-3·σ² = 0.0791, shared head, whole-task pool (EWC λ=1000)",
         load("sgd_scaled_shared_head/results.json")),
        ("the same, EWC λ=400 (`ewc_scale.md`'s conversion for this optimiser)",
         load("sgd_scaled_shared_head/ewc_lambda400/results.json")),
    ]
    rows = []
    for label, run in runs:
        rows.append([label, *[score(record(run, s)) for s in STRATEGIES], revision(run)])
    return table(rows, ["setting (mean / worst R²)", *STRATEGIES, "code"])


def sensitivity_table():
    runs = [("SGD, task heads, validation pool", load("results.json")),
            ("Adam, shared head, whole-task pool", load("adam_shared_head/results.json"))]
    names = []
    for _, run in runs:
        for key in (run or {}).get("sensitivity", {}):
            if key not in names:
                names.append(key)
    rows = [[key, *[score(record(run, None, key)) for _, run in runs]] for key in names]
    return table(rows, ["setting (seed 0)", *[label for label, _ in runs]])


def optimizer_reset_table():
    """Avalanche's hand-written loop (Adam): one optimiser kept, or a new one per task."""
    rows = []
    for label, prefix in (("one optimiser kept (Avalanche)", "plain"),
                          ("a new optimiser per task (skprospective)", "plain_fresh")):
        runs = [load(f"avalanche_adam/{prefix}_seed{i}.json") for i in range(3)]
        recs = [run["results"]["plain torch loop"] if run else None for run in runs]
        rows.append([label, *[score(r) for r in recs]])
    return table(rows, ["no strategy, hand-written loop, Adam", "seed 0", "seed 1", "seed 2"])


def timing_table():
    """One session, the two libraries interleaved: train seconds per round and the median."""
    n_rounds = len(list((HERE / "timing").glob("ours_round*/results.json")))
    rounds = range(1, n_rounds + 1)
    ours = [load(f"timing/ours_round{i}/results.json") for i in rounds]
    ours_ewc = [load(f"timing/ours_ewc_round{i}/results.json") for i in rounds]
    theirs = [load(f"timing/avalanche_round{i}.json") for i in rounds]

    def ours_s(run, name):
        rec = run and run["strategies"].get(name)
        return rec["train_seconds"] if rec and "train_seconds" in rec else None

    def plain_s(run, key):
        rec = run and run["plain_torch_loop"].get(key)
        return rec["train_seconds"] if rec else None

    def theirs_s(run, key):
        rec = run and run["results"].get(key)
        return rec["train_seconds"] if rec else None

    def median(values):
        values = sorted(v for v in values if v is not None)
        if not values:
            return None
        mid = len(values) // 2
        return values[mid] if len(values) % 2 else (values[mid - 1] + values[mid]) / 2

    def pairs(refs, times):
        cells = ["–" if a is None or b is None else f"{a:.1f} / {b:.1f} s ({b / a:.2f}×)"
                 for a, b in zip(refs, times)]
        ratios = [b / a for a, b in zip(refs, times) if a is not None and b is not None]
        ratio = median(ratios)
        return [*cells, "–" if ratio is None else f"{ratio:.2f}×"]

    def singles(times):
        med = median(times)
        return [*("–" if t is None else f"{t:.1f} s" for t in times),
                "–" if med is None else f"{med:.1f} s"]

    rows = [
        ["ours: plain torch loop / none",
         *pairs([plain_s(r, "standardised") for r in ours], [ours_s(r, "none") for r in ours])],
        ["ours: hand-written replay loop on the same samples / replay",
         *pairs([plain_s(r, "standardised, replay") for r in ours],
                [ours_s(r, "replay") for r in ours])],
        ["Avalanche: plain torch loop / Naive",
         *pairs([theirs_s(r, "plain torch loop") for r in theirs],
                [theirs_s(r, "Naive") for r in theirs])],
        ["Avalanche: hand-written ER loop / Replay",
         *pairs([theirs_s(r, "plain ER loop") for r in theirs],
                [theirs_s(r, "Replay (mem_size=3000)") for r in theirs])],
        ["ours: replay", *singles([ours_s(r, "replay") for r in ours])],
        ["Avalanche: Replay", *singles([theirs_s(r, "Replay (mem_size=3000)") for r in theirs])],
        ["ours: GEM", *singles([ours_s(r, "gem") for r in ours])],
        ["Avalanche: GEM", *singles([theirs_s(r, "GEM (patterns_per_exp=600)") for r in theirs])],
        ["ours: EWC λ=1000", *singles([ours_s(r, "ewc") for r in ours_ewc])],
        ["Avalanche: EWC λ=10", *singles([theirs_s(r, "EWC (lambda=10, separate)")
                                          for r in theirs])],
    ]
    revs = sorted({revision(r) for r in ours + ours_ewc})
    torch = sorted({r["machine"]["torch"] for r in theirs if r})
    header = ["", *[f"round {i}" for i in rounds], "median"]
    return table(rows, header), revs, torch


def render():
    """The text of ``summary.md`` from the recorded results."""
    shared, shared_revs = shared_head_table()
    timing, timing_revs, av_torch = timing_table()
    text = f"""# Strategy benchmark: every recorded run side by side (generated by `summary.py`)

EPIC OA08, hip angle from the 12 IMU channels, speeds 0.4 → 1.2 m/s in sequence, causal
windows of 32, first 80 % of each speed for training, last 20 % for testing, 3-block TCN
(32 channels), batch 100, 5 epochs per task, rehearsal budget 3000, one torch thread.
Each cell is the mean / worst per-task test R² after the fifth speed. Every number below
is read from a `results.json` in this folder (`rerun_all.sh` writes them all); the code
revision of each run is given.

## Against Avalanche: one shared head, Adam lr 1e-3, whole-task rehearsal pool, seeds 0–2

{shared}

Code: {', '.join(shared_revs)}. Avalanche re-measured: `timing/avalanche_round1.json`
(SGD lr 1e-3 momentum 0.9 on the target in degrees, the issue's recipe) and
`avalanche_adam/seed0|1|2.json` (`avalanche_anchor.py --optimizer adam`: the same optimiser
as ours, like for like; EWC there is Avalanche's λ=10, the value ours is converted from).

Our "none" forgets more than Avalanche's Naive with the same optimiser. A new optimiser
per task (our `partial_fit`; Avalanche keeps one) is not the reason:

{optimizer_reset_table()}

## Every setting, seed 0

{settings_table()}

Each run's headline parameters are its strategies' defaults (EWC λ=2, SI c=1) except where
the row says otherwise; the SGD shared-head rows ran none, replay and GEM (and EWC in its own
row) only.

## Sensitivity runs, seed 0

{sensitivity_table()}

## Time, one session: ours and Avalanche interleaved (SGD lr 1e-3, shared head)

{timing}

"a / b s (r×)": a reference loop's train seconds, the strategy's, and their ratio (the
median column is the median ratio). Our
code: {', '.join(timing_revs)}; Avalanche 0.6.0 on torch {', '.join(av_torch) or '–'}.
The work is not identical (see `README.md`): the like-for-like number is each library's
ratio to its own hand-written loop.
"""
    return text


def main():
    text = render()
    (HERE / "summary.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
