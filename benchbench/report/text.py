"""How a missing value and a row key read as text."""

from __future__ import annotations

import math
from typing import Any

MISSING = "–"
"""How a value that a record does not have is shown: never as zero."""


def is_missing(value: Any) -> bool:
    """True for None and float NaN."""
    return value is None or (isinstance(value, float) and math.isnan(value))


def key_text(value: Any) -> str:
    """A row key as text: MISSING for NaN, whole floats without their .0."""
    if is_missing(value):
        return MISSING
    return str(int(value)) if isinstance(value, float) and value.is_integer() else str(value)
