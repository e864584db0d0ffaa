"""Range checks of config values: each problem is one line naming the key, the value and what is expected."""

from __future__ import annotations

import math
from typing import Any, Sequence

from benchbench.core.problems import ConfigProblem


def found(*problems: ConfigProblem | None) -> list[ConfigProblem]:
    """The problems that were found (the checks below give None for a good value)."""
    return [p for p in problems if p is not None]


def is_number(value: Any) -> bool:
    """Whether a parsed value is an int or float, not a boolean (YAML's and JSON's `true` is no number)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def is_finite_number(value: Any) -> bool:
    """Whether a parsed value is a finite number; an integer too large for a float (1e400 written out) is not."""
    if not is_number(value):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def between(key: str, value: Any, low: float, high: float, integer: bool = False) -> ConfigProblem | None:
    """A problem unless low <= value <= high (an integer where `integer`)."""
    kind = "an integer" if integer else "a number"
    ok = is_finite_number(value) and low <= value <= high and (not integer or value == int(value))
    return None if ok else ConfigProblem(key, value, f"{kind} in {low}..{high}")


def at_least(key: str, value: Any, low: float, integer: bool = False) -> ConfigProblem | None:
    """A problem unless value >= low and finite (an integer where `integer`)."""
    kind = "an integer" if integer else "a finite number"
    ok = is_finite_number(value) and value >= low and (not integer or value == int(value))
    return None if ok else ConfigProblem(key, value, f"{kind} >= {low}")


def positive(key: str, value: Any) -> ConfigProblem | None:
    """A problem unless value is a finite number > 0."""
    ok = is_finite_number(value) and value > 0
    return None if ok else ConfigProblem(key, value, "a finite number > 0")


def one_of(key: str, value: Any, choices: Sequence[Any]) -> ConfigProblem | None:
    """A problem unless value is one of `choices`."""
    return None if value in choices else ConfigProblem(key, value, "one of " + ", ".join(map(repr, choices)))


def positive_range(low_key: str, low: Any, high_key: str, high: Any) -> list[ConfigProblem]:
    """Problems unless 0 < low <= high, both finite (a scale range, a pair of thresholds)."""
    problems = found(positive(low_key, low), positive(high_key, high))
    if not problems and high < low:
        problems.append(ConfigProblem(high_key, high, f"a number >= {low_key} ({low})"))
    return problems
