"""Property-based fuzzing in two depths: a few examples per test in the default suite, thousands under -m slow."""

from __future__ import annotations

from typing import Any, Callable

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st


def depths(quick: int, deep: int) -> pytest.MarkDecorator:
    """Parametrize a fuzz test by `examples`: `quick` in the default suite, `deep` under -m slow."""
    return pytest.mark.parametrize("examples", [
        pytest.param(quick, id=f"{quick}-examples"),
        pytest.param(deep, id=f"{deep}-examples", marks=pytest.mark.slow),
    ])


def fuzz(examples: int, check: Callable[..., None], **strategies: st.SearchStrategy[Any]) -> None:
    """Run `check` on `examples` examples drawn from `strategies` (keyword arguments of `check`), shrinking a failure."""
    settings(max_examples=examples, deadline=None, suppress_health_check=[HealthCheck.too_slow])(
        given(**strategies)(check))()
