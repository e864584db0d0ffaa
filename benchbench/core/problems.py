"""Problems of input, collected and raised as one error: bad files (Problem) and bad config values (ConfigProblem)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Iterable, Sequence


@dataclass(frozen=True)
class Problem:
    """One bad file (or folder) and what is wrong with it."""

    path: Path
    reason: str

    def __str__(self) -> str:
        # a file name that is not valid UTF-8 is shown with escapes, so printing the report cannot fail
        return f"{self.path}: {self.reason}".encode("utf-8", "backslashreplace").decode("utf-8")


class BadInputError(ValueError):
    """Input data that cannot be used; `problems` lists each bad file and why."""

    def __init__(self, what: str, problems: list[Problem]) -> None:
        self.problems = list(problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{what}: {len(self.problems)} problem(s)\n{lines}")


@dataclass(frozen=True)
class ConfigProblem:
    """One config value outside what its key accepts."""

    key: str
    value: Any
    expected: str

    def __str__(self) -> str:
        return f"{self.key}={self.value!r}: expected {self.expected}"

    def under(self, prefix: str) -> "ConfigProblem":
        """The same problem with its key written under `prefix` (corruption.severity for severity)."""
        return replace(self, key=f"{prefix}.{self.key}")


class ConfigError(ValueError):
    """Config values out of their ranges; the message is one line listing every problem."""

    def __init__(self, problems: Sequence[ConfigProblem]) -> None:
        self.problems = list(problems)
        super().__init__("; ".join(map(str, self.problems)))


def raise_if_any(problems: Iterable[Problem | ConfigProblem], what: str | None = None) -> None:
    """Raise one error naming every problem, if there are any: BadInputError under `what` for files, else ConfigError."""
    problems = list(problems)
    if problems:
        raise BadInputError(what, problems) if what is not None else ConfigError(problems)
