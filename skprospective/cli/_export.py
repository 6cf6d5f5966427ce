"""The ``skprospective export`` sub-command: write a device artifact from a saved model."""

import argparse
from pathlib import Path

_EPILOG = """\
The artifact holds only what inference needs (backbone, the chosen task heads, the
input/output scaling and metadata), no training data: keep the model file to learn on.
ONNX runs with onnxruntime alone; .pt2 runs with torch (load it only from sources you
trust). Both need the deploy extra to write: pip install 'skprospective[deploy]'.

example:
  skprospective export --model knee.pt --out knee.onnx --task walking --task squat \\
      --sampling-rate 100 --output-names knee_angle_r --units deg
"""


def register(subparsers):
    """Add the ``export`` sub-command to an :mod:`argparse` ``subparsers`` object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers()`` returned.

    Returns
    -------
    parser : argparse.ArgumentParser
        The ``export`` parser; its default ``func`` runs the command.
    """
    p = subparsers.add_parser(
        "export",
        help="write a small device artifact (ONNX or torch.export) from a saved model",
        description="Write the inference graph of a model saved with "
        "skprospective.save_model, with its metadata, as one small file for a device.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--model", required=True, type=Path,
                   help="model file written by skprospective.save_model")
    p.add_argument("--out", required=True, type=Path, help="artifact file to write")
    p.add_argument("--format", choices=("onnx", "pt2"), default=None,
                   help="onnx (onnxruntime; the default) or pt2 (torch.export); default: "
                   "pt2 when --out ends in .pt2, else onnx")
    p.add_argument("--task", dest="tasks", action="extend", nargs="+", metavar="TASK",
                   help="task head(s) to include, repeatable (default: every task)")
    p.add_argument("--sampling-rate", type=_positive_float, metavar="HZ",
                   help="sensor sampling rate the model was trained at, recorded in the "
                   "metadata (default: unknown)")
    p.add_argument("--output-names", type=_names, metavar="NAMES",
                   help="comma-separated name of each output, e.g. knee_angle_r "
                   "(default: unknown)")
    p.add_argument("--units", type=_names, metavar="UNITS",
                   help="unit of the outputs, one for all or comma-separated per output, "
                   "e.g. deg (default: unknown)")
    p.set_defaults(func=run)
    return p


def run(args):
    """Run the ``export`` sub-command from parsed ``args``; returns the exit code."""
    from ..deploy import export_model
    from ._stream import load_estimator, resolve_task

    estimator = load_estimator(args.model)
    tasks = None if args.tasks is None else [resolve_task(estimator, t) for t in args.tasks]
    fmt = args.format or ("pt2" if args.out.suffix.lower() == ".pt2" else "onnx")
    units = args.units[0] if args.units and len(args.units) == 1 else args.units
    meta = export_model(estimator, args.out, tasks=tasks, format=fmt,
                        sampling_rate=args.sampling_rate, output_names=args.output_names,
                        units=units)
    size = args.out.stat().st_size
    print(f"wrote {args.out} ({fmt}, {size / 1024:.0f} KB): tasks {meta['tasks']}, window "
          f"{meta['window']}, {meta['n_features']} features -> {meta['n_outputs']} "
          f"output(s); sha256 {meta['content_sha256'][:16]}")
    return 0


def _positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def _names(text):
    return [v.strip() for v in text.split(",") if v.strip()]
