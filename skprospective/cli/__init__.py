"""The ``skprospective`` command: ``demo``, ``export``, ``reproduce`` and ``stream`` sub-commands.

Errors are one line on stderr, ``skprospective: error: <message>``, with exit code 2
for a usage error (a bad option or value) and 1 for a failure while running (a missing
or unreadable file, a file that is not a model, a CSV without the model's columns, limits
outside the DBC's range, an unknown task...); no traceback unless ``--debug`` is given.
A sub-command signals an expected failure by raising ``CommandError`` (or
``UsageError``); ``OSError``, ``ValueError`` and ``ImportError`` are shown the same
way, and anything else as one line that names the exception and suggests ``--debug``.
"""

import argparse
import sys
import traceback
import warnings

__all__ = ["main"]

PROG = "skprospective"


class CommandError(Exception):
    """An expected failure of a sub-command: one line on stderr, exit code ``code``.

    :func:`main` prints ``skprospective: error: <message>`` (no traceback unless
    ``--debug``) and returns ``code``.

    Parameters
    ----------
    message : str
        One line saying what went wrong (and, when it helps, what to do).
    code : int, default=1
        The exit code: 1 for a failure while running, 2 for a usage error.
    """

    def __init__(self, message, code=1):
        super().__init__(message)
        self.code = code


class UsageError(CommandError):
    """A usage error (bad option or value): exit code 2."""

    def __init__(self, message):
        super().__init__(message, code=2)


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (no usage block) and exit code 2."""

    def error(self, message):
        where = self.prog[len(PROG):].strip()
        raise UsageError(f"{where + ': ' if where else ''}{message} "
                         f"(see '{self.prog} --help')")


def build_parser():
    """The ``skprospective`` argument parser with every sub-command registered.

    Returns
    -------
    parser : argparse.ArgumentParser
    """
    from .. import __version__
    from ._demo import register as register_demo
    from ._export import register as register_export
    from ._reproduce import register as register_reproduce
    from ._stream import register as register_stream

    parser = _Parser(prog=PROG, description=__doc__.splitlines()[0],
                     epilog="Run 'skprospective <command> --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}",
                        help="print the version and exit")
    parser.add_argument("--debug", action="store_true",
                        help="on an error, print the full traceback as well")
    sub = parser.add_subparsers(dest="command", required=True, metavar="<command>")
    for register in (register_demo, register_export, register_reproduce, register_stream):
        register(sub)
    for command in sub.choices.values():  # --debug also after the sub-command
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="on an error, print the full traceback as well")
    return parser


def main(argv=None):
    """Entry point of the ``skprospective`` console script (and ``python -m skprospective``).

    Parameters
    ----------
    argv : list of str, default=None
        The arguments (default: the process's command line).

    Returns
    -------
    code : int
        The exit code: 0 success, 1 failure while running, 2 usage error, 130
        interrupted.

    Examples
    --------
    >>> from skprospective.cli import main
    >>> main(["stream", "--help"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    SystemExit: 0
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return args.func(args) or 0
    except KeyboardInterrupt:
        _report("interrupted", debug)
        return 130
    except CommandError as error:
        _report(str(error), debug and error.code != 2)
        return error.code
    except (OSError, ValueError, ImportError) as error:
        _report(_describe(error), debug)
        return 1
    except Exception as error:  # a bug: still one line, the traceback with --debug
        _report(f"unexpected {type(error).__name__}: {_first_line(error)} (run with --debug "
                "for the traceback and report it)", debug)
        return 1


def _report(message, debug):
    if debug:
        traceback.print_exc()
    print(f"{PROG}: error: {message}", file=sys.stderr)


def _first_line(error):
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _describe(error):
    if isinstance(error, OSError) and error.strerror:
        target = f" {error.filename!s}" if error.filename else ""
        return f"cannot access{target}: {error.strerror}"
    return _first_line(error)


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"{PROG}: warning: {_first_line(message)}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
