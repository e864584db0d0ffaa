"""Reading torch files without running code: tensors and plain data only.

torch.load with weights_only=True unpickles tensors, dicts, lists, tuples, strings and numbers
and refuses any other global, so a file carrying a pickled payload is refused before the payload
can run. Every checkpoint benchbench reads goes through `load_weights_only`.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path
from typing import Any

import torch


class CheckpointRefused(ValueError):
    """A torch file that cannot be read as tensors and plain data; the message names the file."""


def load_weights_only(path: str | Path) -> Any:
    """The contents of a torch file, on the CPU; CheckpointRefused where it holds anything but tensors and plain data."""
    target = Path(path)
    try:
        return torch.load(target, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        raise CheckpointRefused(f"checkpoint {target} refused: not tensors and plain data only "
                                f"({unsupported_global(exc)}); benchbench loads weights-only checkpoints") from None
    # a truncated or foreign file: torch's zip reader fails with RuntimeError, a text file as the legacy
    # format with KeyError, others with whatever their bytes make of its parser
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointRefused(f"checkpoint {target} is not a readable torch file: {type(exc).__name__}: {first}") from None


def unsupported_global(exc: pickle.UnpicklingError) -> str:
    """What torch refused to unpickle ('Unsupported global: GLOBAL io.open'), else the first line of its message."""
    found = re.search(r"Unsupported (global: GLOBAL \S+|operand \S+)", str(exc))
    if found:
        return found.group(0)
    return (str(exc).strip().splitlines() or ["unpickling refused"])[0]
