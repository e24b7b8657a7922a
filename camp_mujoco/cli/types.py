"""argparse ``type`` callables shared by the ``camp`` subcommands: each turns the text of
one option into a value or raises ``argparse.ArgumentTypeError`` with a message naming the
bad text (argparse prints it with the option's name and exits with status 2)."""

from __future__ import annotations

import argparse
import math

__all__ = ["int_at_least", "positive_float", "csv_list"]


def int_at_least(minimum: int):
    """An argparse ``type`` accepting integers >= ``minimum`` (a clear message otherwise)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be >= {minimum}")
        return value
    return parse


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def csv_list(text: str) -> list[str]:
    """argparse type: ``"a, b,,c"`` -> ``["a", "b", "c"]``."""
    return [item.strip() for item in text.split(",") if item.strip()]
