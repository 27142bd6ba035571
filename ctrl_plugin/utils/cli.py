"""Command-line helpers: argparse value types that refuse out-of-range options with a clear
message (a negative ``--workers`` or ``--max-points`` must not run and silently produce
nothing), and :func:`run_cli`, which turns bad input into ``error: …`` and exit status 2."""
import argparse
import math
import os
import sys
from typing import Any, Callable, List, Optional, Sequence


def _at_least(kind, minimum, text: str):
    """``kind(text)``, finite and ``>= minimum``, or an ``ArgumentTypeError`` saying why."""
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'{text!r} is not {"an integer" if kind is int else "a number"}') from None
    if isinstance(value, float) and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    if value < minimum:
        raise argparse.ArgumentTypeError(f'{value} must be >= {minimum}')
    return value


def positive_int(text: str) -> int:
    """An int ≥ 1."""
    return _at_least(int, 1, text)


def non_negative_int(text: str) -> int:
    """An int ≥ 0."""
    return _at_least(int, 0, text)


def non_negative_float(text: str) -> float:
    """A finite float ≥ 0."""
    return _at_least(float, 0, text)


# bad input our own checks report (a raise in this project's files); anything else, or
# any of these raised inside a library, is unexpected and keeps its traceback
BAD_INPUT_ERRORS = (ValueError, OSError, KeyError)
DEBUG_FLAG = '--debug'
DEBUG_ENV = 'CTRL_PLUGIN_DEBUG'
_PROJECT_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _raised_here(err: BaseException) -> bool:
    """Whether the innermost Python frame of ``err``'s traceback is a file of this project
    (``ctrl_plugin/``, ``tools/``, ``benchmarks/``, ``configs/``)."""
    tb = err.__traceback__
    if tb is None:
        return False
    while tb.tb_next is not None:
        tb = tb.tb_next
    path = os.path.abspath(tb.tb_frame.f_code.co_filename)
    return any(path.startswith(os.path.join(_PROJECT_ROOT, d) + os.sep)
               for d in ('ctrl_plugin', 'tools', 'benchmarks', 'configs'))


def _message(err: BaseException) -> str:
    if isinstance(err, KeyError) and len(err.args) == 1:
        return str(err.args[0])
    return str(err) or type(err).__name__


def run_cli(main: Callable[[List[str]], Any], argv: Optional[Sequence[str]] = None,
            exit_code: Callable[[Any], int] = lambda result: int(result or 0)) -> int:
    """Run a tool's ``main(argv)`` the way argparse reports bad input: a ``SystemExit`` with a
    message, or a ValueError / OSError / KeyError raised by this project's checks, prints
    ``error: <message>`` to stderr and returns 2 (nothing else is printed). ``--debug`` on the
    command line (taken out of ``argv``) or ``CTRL_PLUGIN_DEBUG=1`` lets the exception through
    with its traceback. Other exceptions, and the same types raised inside a library, always
    show their traceback. ``exit_code`` maps ``main``'s result to the exit status.

    Use: ``sys.exit(run_cli(main))`` under ``if __name__ == '__main__':`` (tests call ``main``
    directly and see the exceptions).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = DEBUG_FLAG in argv or os.environ.get(DEBUG_ENV, '') not in ('', '0')
    argv = [a for a in argv if a != DEBUG_FLAG]
    if debug:
        return exit_code(main(argv))
    try:
        return exit_code(main(argv))
    except SystemExit as err:
        if isinstance(err.code, str):
            print(f'error: {err.code}', file=sys.stderr)
            return 2
        raise
    except BAD_INPUT_ERRORS as err:
        if not _raised_here(err):
            raise
        print(f'error: {_message(err)}\n(run with {DEBUG_FLAG} or {DEBUG_ENV}=1 for the '
              'traceback)', file=sys.stderr)
        return 2
