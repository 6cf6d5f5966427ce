"""The ``skprospective`` command: ``demo`` and ``stream`` sub-commands."""

import argparse
import sys

from ._demo import register as register_demo
from ._stream import register as register_stream

__all__ = ["main"]


def main(argv=None):
    """Entry point of the ``skprospective`` console script.

    Parameters
    ----------
    argv : list of str, default=None
        The arguments (default: the process's command line).

    Returns
    -------
    code : int
        The exit code.

    Examples
    --------
    >>> from skprospective.cli import main
    >>> main(["stream", "--help"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    SystemExit: 0
    """
    parser = argparse.ArgumentParser(prog="skprospective", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    register_demo(sub)
    register_stream(sub)
    args = parser.parse_args(argv)
    return args.func(args) or 0


if __name__ == "__main__":
    sys.exit(main())
