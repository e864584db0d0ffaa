"""Every key and fingerprint benchbench makes: one digest (SHA-256, hex), one canonical JSON, one short form.

A fingerprint names content (a weights file, a data set, arrays) in full; a key names a folder or
record by its parameters and is the fingerprint's first KEY_CHARS characters.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

KEY_CHARS = 16
"""Hex characters of a key (64 bits): record names, cache folders, cached files."""

_CHUNK = 1 << 20


def canonical_json(value: Any) -> str:
    """The one JSON text of a JSON-able value that every hash reads: sorted keys, no spaces, str() for the rest."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


class Digest:
    """A SHA-256 fed piece by piece: text, bytes, arrays (dtype, shape and data) and files."""

    def __init__(self, *parts: str | bytes) -> None:
        self._sha = hashlib.sha256()
        for part in parts:
            self.add(part)

    def add(self, part: str | bytes) -> "Digest":
        """Feed text (UTF-8) or bytes."""
        self._sha.update(part.encode() if isinstance(part, str) else part)
        return self

    def add_array(self, array: np.ndarray) -> "Digest":
        """Feed an array's dtype, shape and C-ordered bytes, so that a reshaped or recast array differs."""
        contiguous = np.ascontiguousarray(array)
        self.add(f"{contiguous.dtype.str}:{contiguous.shape}\n")
        return self.add(contiguous.tobytes())

    def add_file(self, path: str | Path) -> "Digest":
        """Feed a file's bytes."""
        with open(path, "rb") as handle:
            for chunk in iter(lambda: handle.read(_CHUNK), b""):
                self._sha.update(chunk)
        return self

    def hex(self) -> str:
        """The full fingerprint (64 hex characters)."""
        return self._sha.hexdigest()

    def key(self) -> str:
        """The short form (KEY_CHARS hex characters)."""
        return self.hex()[:KEY_CHARS]


def fingerprint_of(value: Any) -> str:
    """Full fingerprint of a JSON-able value (its canonical JSON)."""
    return Digest(canonical_json(value)).hex()


def key_of(value: Any) -> str:
    """Short key of a JSON-able value (its canonical JSON)."""
    return Digest(canonical_json(value)).key()


def file_fingerprint(path: str | Path) -> str:
    """Full fingerprint of a file's bytes."""
    return Digest().add_file(path).hex()
