"""argparse value types that refuse out-of-range options with a clear message (a negative
``--workers`` or ``--max-points`` must not run and silently produce nothing)."""
import argparse
import math


def _number(kind, text: str, name: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not {name}') from None
    if isinstance(value, float) and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def positive_int(text: str) -> int:
    """An int ≥ 1."""
    value = _number(int, text, 'an integer')
    if value < 1:
        raise argparse.ArgumentTypeError(f'{value} must be >= 1')
    return value


def non_negative_int(text: str) -> int:
    """An int ≥ 0."""
    value = _number(int, text, 'an integer')
    if value < 0:
        raise argparse.ArgumentTypeError(f'{value} must be >= 0')
    return value


def non_negative_float(text: str) -> float:
    """A finite float ≥ 0."""
    value = _number(float, text, 'a number')
    if value < 0:
        raise argparse.ArgumentTypeError(f'{value} must be >= 0')
    return value
