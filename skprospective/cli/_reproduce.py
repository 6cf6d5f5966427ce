"""The ``skprospective reproduce`` sub-command: test the paper's claims and write a report."""

import argparse
import os
import shlex
import sys
from pathlib import Path

from . import UsageError
from ._stream import _positive_int

_DESCRIPTION = """\
Test every claim of Dey et al. (TMLR 2025) on real gait data, over seeds, and write a
self-contained report (report.html, report.md, figures/, results.json) into --out.
--quick (the default): 3 seeds, the bundled OpenCap data, reduced epochs, about 10
minutes on 2 cores. --full: 10 seeds, every dataset found in --data-dir, the estimators'
default budgets (hours). See docs/reproduce.md."""


def register(subparsers):
    """Add the ``reproduce`` sub-command to an :mod:`argparse` ``subparsers`` object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers()`` returned.

    Returns
    -------
    parser : argparse.ArgumentParser
        The ``reproduce`` parser.

    Examples
    --------
    >>> import argparse
    >>> parser = argparse.ArgumentParser(prog="skprospective")
    >>> sub = parser.add_subparsers(dest="command")
    >>> args = register(sub).parse_args(["--full", "--seeds", "12"])
    >>> args.full, args.seeds, args.out
    (True, 12, PosixPath('skprospective-report'))
    """
    parser = subparsers.add_parser(
        "reproduce", help="test every claim of the paper on real data and write a report",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true",
                      help="3 seeds, bundled data only, reduced epochs (the default)")
    mode.add_argument("--full", action="store_true",
                      help="10 seeds, every dataset in --data-dir, default budgets")
    parser.add_argument("--data-dir", type=Path, default=None,
                        help="folder holding the shared datasets (EPIC, CMU, Hamner)")
    parser.add_argument("--seeds", type=_positive_int, default=None,
                        help="number of seeds, 0..N-1 (default: 3 quick, 10 full)")
    parser.add_argument("--out", type=Path, default=Path("skprospective-report"),
                        help="report folder (default: ./skprospective-report/)")
    parser.add_argument("--jobs", type=_positive_int, default=None,
                        help="parallel runs, one torch thread each (default: every core, or every "
                             "Dask worker with --scheduler)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on a Dask scheduler at ADDRESS (e.g. tcp://host:8786)")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bar and no per-section lines")
    # Private: a tiny configuration for the test suite (not a stable interface).
    parser.add_argument("--preset", choices=("tiny",), default=None, help=argparse.SUPPRESS)
    parser.set_defaults(func=run)
    return parser


def run(args):
    """Run the sub-command from parsed ``args``; returns the exit code."""
    from ..evaluation import reproduce

    if args.data_dir is not None and not args.data_dir.is_dir():
        raise UsageError(f"--data-dir {args.data_dir} does not exist or is not a folder")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a folder")
    mode = "full" if args.full else "quick"
    # With a Dask scheduler and no --jobs, every worker of the cluster is used.
    jobs = args.jobs if args.jobs is not None else (
        None if args.scheduler else (os.cpu_count() or 1))
    command = "skprospective " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if (
        sys.argv and Path(sys.argv[0]).name.startswith("skprospective")) else None
    # Failures are reported by the ``skprospective`` entry point: one line, --debug for more.
    result = reproduce(mode, data_dir=args.data_dir, seeds=args.seeds, out=args.out,
                       n_jobs=jobs, scheduler=args.scheduler, progress=not args.quiet,
                       command=command or _command(args, mode, jobs),
                       config={"preset": args.preset} if args.preset else None)
    if not args.quiet:
        print(verdict_table(result))
        print(f"report: {args.out / 'report.html'} (also report.md, results.json, figures/); "
              f"wall time {result.provenance['wall_seconds']:.0f} s")
    return 0


def verdict_table(result):
    """The verdict of every section as a plain-text table (what the command prints last).

    Parameters
    ----------
    result : skprospective.evaluation.ReproduceResult

    Returns
    -------
    text : str
        One line per section: number, claim, the paper's figure or table, dataset,
        verdict and the count of comparisons per verdict (or why it was skipped).

    Examples
    --------
    >>> import pandas as pd
    >>> from skprospective.evaluation import ReproduceResult
    >>> empty = ReproduceResult(sections=[], runs=pd.DataFrame(), config={},
    ...                         provenance={}, datasets=[])
    >>> print(verdict_table(empty))
    Verdicts: none (no section ran)
    """
    rows = [(str(s.number), s.key, s.paper_ref, s.dataset,
             s.verdict or s.status, s.summary_line() if s.status == "done" else s.reason)
            for s in result.sections]
    if not rows:
        return "Verdicts: none (no section ran)"
    head = ("§", "claim", "paper", "dataset", "verdict", "comparisons")
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(5)]

    def line(row):
        cells = [c.ljust(w) for c, w in zip(row[:5], widths, strict=True)]
        return "  ".join([*cells, row[5]]).rstrip()

    rule = "  ".join("-" * w for w in widths) + "  " + "-" * 11
    title = ("Verdicts (rule: corrected Wilcoxon p < 0.05 in the paper's direction = holds; "
             "see the report)")
    return "\n".join([title, line(head), rule, *map(line, rows)])


def _command(args, mode, jobs):
    """The equivalent command line, when the process is not the console script."""
    parts = ["skprospective", "reproduce", f"--{mode}"]
    if args.data_dir is not None:
        parts += ["--data-dir", str(args.data_dir)]
    if args.seeds is not None:
        parts += ["--seeds", str(args.seeds)]
    parts += ["--out", str(args.out)] + (["--jobs", str(jobs)] if jobs is not None else [])
    if args.scheduler:
        parts += ["--scheduler", args.scheduler]
    if args.quiet:
        parts.append("-q")
    return " ".join(shlex.quote(p) for p in parts)
