"""The two type tests every config and math-module check shares.

A bool is an int to Python, and NaN fails every comparison silently, so "is this a number" needs
more than isinstance; each check states its own range and message on top of these.
"""

from __future__ import annotations

import math


def is_real(value) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_int(value) -> bool:
    """An int (not a bool)."""
    return isinstance(value, int) and not isinstance(value, bool)
