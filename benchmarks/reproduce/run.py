"""The recorded ``skprospective reproduce`` runs: estimate ``--full``'s cost from a quick run.

The runs themselves are ``skprospective reproduce --quick --out benchmarks/reproduce/quick``
(what ``scripts/main.sh`` runs) and ``skprospective reproduce --full --data-dir
../shared/datasets``; this script estimates the wall time of the second from the first.

Reads a quick run's ``results.json`` (its per-run CPU seconds) and the sizes of every
dataset in ``--data-dir``, and prints the estimate the report's provenance gives, now with
every dataset included (a quick run without ``--data-dir`` cannot size them)::

    python benchmarks/reproduce/run.py quick/results.json \\
        --data-dir ../shared/datasets --jobs 2
"""

import argparse
import json
from types import SimpleNamespace

from skprospective.evaluation import ReproduceResult
from skprospective.evaluation._reproduce import _estimate_full, _load_datasets, _make_config


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="results.json of a quick run (or its folder)")
    parser.add_argument("--data-dir", required=True, help="folder of the shared datasets")
    parser.add_argument("--jobs", type=int, default=2, help="parallel runs of --full")
    args = parser.parse_args(argv)
    quick = ReproduceResult.load(args.results)
    config = _make_config("quick", len(quick.config["seeds"]), {
        k: quick.config[k] for k in ("max_epochs", "dynamics_epochs", "step")})
    _, records = _load_datasets(config, args.data_dir, "quick")
    measured = {d["name"]: d for d in quick.datasets}
    for record in records:  # the quick run's own (reduced) sizes of the data it ran
        if record["name"] in measured and measured[record["name"]].get("n_train"):
            record.update({k: measured[record["name"]][k] for k in ("n_train", "streams")})
    results = SimpleNamespace(runs=quick.runs, closed=quick.data.get("closed_loop"))
    estimate = _estimate_full(results, records, config, args.jobs)
    print(json.dumps({"hours_wall": estimate["wall_seconds"] / 3600,
                      "core_hours": estimate["core_seconds"] / 3600,
                      "per_part_core_hours": {k: v / 3600 for k, v in
                                              estimate["per_part_core_seconds"].items()},
                      "not_included": estimate["not_included"],
                      "method": estimate["method"]}, indent=1))


if __name__ == "__main__":
    main()
