"""Physical ranges of the numeric scenario fields, checked once, with the field named.

A range is what a real camera, robot or run can have, not what the arithmetic survives: a
focal length of 1e300 px or a period of 1e-300 s passes "> 0" and then overflows or never
finishes.  Each section module declares ``RANGES = {field: Range(...)}`` and its ``validate``
calls :func:`check_ranges`; docs/scenarios.md shows the same text (``Range.text``), which a test
checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drake_vs.scenario.errors import Where


@dataclass(frozen=True)
class Range:
    """``low <= value <= high`` (or strict where ``*_open``); None: no bound on that side.
    ``zero_allowed``: 0 is also accepted (a period of 0 means continuous)."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    unit: str = ""
    zero_allowed: bool = False

    def contains(self, value: float) -> bool:
        if self.zero_allowed and value == 0:
            return True
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        if self.high is not None and (value >= self.high if self.high_open else value > self.high):
            return False
        return True

    def text(self) -> str:
        """The range as docs/scenarios.md shows it, e.g. ``(0, 1e3]`` or ``0 or [1e-6, 1e3]``."""
        low = "-inf" if self.low is None else number_text(self.low)
        high = "inf" if self.high is None else number_text(self.high)
        interval = f"{'(' if self.low_open or self.low is None else '['}{low}, {high}{')' if self.high_open or self.high is None else ']'}"
        return f"0 or {interval}" if self.zero_allowed else interval

    def check(self, where: Where, value) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return  # types are checked when loading
        if not math.isfinite(value):
            where.fail(f"must be a finite number, got {value}")
        if not self.contains(value):
            unit = f" {self.unit}" if self.unit else ""
            where.fail(f"{number_text(value)}{unit} is outside its range {self.text()}{unit}")


def number_text(x: float) -> str:
    """``1e6``, ``2.5e-9``, ``0.04``: ``%g`` without the exponent's sign and padding."""
    text = f"{x:g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}e{int(exponent)}"
    return text


def check_ranges(obj, where: Where, ranges: dict[str, Range]) -> None:
    """Check each listed field of ``obj`` (None: not given, skipped); a list (of lists) of
    numbers is checked entry by entry, naming the entry."""
    for name, rng in ranges.items():
        value = getattr(obj, name)
        if value is None:
            continue
        _check_value(where.field(name), value, rng)


def _check_value(where: Where, value, rng: Range) -> None:
    if isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            _check_value(Where(where.source, f"{where.path}[{i}]"), item, rng)
    else:
        rng.check(where, value)
