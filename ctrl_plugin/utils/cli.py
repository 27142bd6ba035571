"""argparse value types that refuse out-of-range options with a clear message (a negative
``--workers`` or ``--max-points`` must not run and silently produce nothing)."""
import argparse
import math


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
