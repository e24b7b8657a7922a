"""Exceptions raised by the radio package.

All derive from ``ValueError`` so callers that only care about "bad input" can catch that.
"""

from __future__ import annotations

__all__ = ["PathLossRangeError", "RadioMapError", "CsvError"]


class PathLossRangeError(ValueError):
    """A distance or carrier frequency lies outside a path-loss model's validity range.

    Attributes:
        quantity: ``"distance"`` or ``"frequency"``.
        value: the first offending value (m or GHz).
        valid: the ``(low, high)`` validity interval.
        model: the model name.
    """

    def __init__(self, model: str, quantity: str, value: float, valid: tuple[float, float]):
        self.model, self.quantity, self.value, self.valid = model, quantity, float(value), valid
        unit = "m" if quantity == "distance" else "GHz"
        super().__init__(
            f"{model}: {quantity} {float(value):g} {unit} outside the valid range "
            f"[{valid[0]:g}, {valid[1]:g}] {unit}"
        )


class RadioMapError(ValueError):
    """A radio-map file (or measurement import) is missing, malformed or inconsistent.

    The message names the file, the field and the offending value or shape.
    """


class CsvError(RadioMapError):
    """A measurement CSV file is malformed.

    Attributes:
        path: the file.
        line: 1-based line number in the file (None for whole-file problems).
        column: the offending column name (None if not column-specific).
        value: the offending raw value (None if not value-specific).
    """

    def __init__(self, path: object, message: str, line: int | None = None,
                 column: str | None = None, value: object = None):
        self.path, self.line, self.column, self.value = str(path), line, column, value
        where = f"{path}"
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column!r}"
        if value is not None:
            where += f", value {value!r}"
        super().__init__(f"{where}: {message}")
