"""One error that lists every bad input file with what is wrong with it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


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


def raise_if_any(what: str, problems: list[Problem]) -> None:
    """Raise one BadInputError naming every problem, if there are any."""
    if problems:
        raise BadInputError(what, problems)
