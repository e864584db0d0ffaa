"""Hashes of generated stills as support/stills_reference.json holds them: decoded pixels and label bytes."""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

from benchbench.data.labelme import read_image
from benchbench.data.synthetic.stills import StillsSpec, crop_splits, render_scene

REFERENCE = json.loads((Path(__file__).parent / "stills_reference.json").read_text())


def written_hashes(root: Path) -> dict[str, dict[str, str]]:
    """SHA-256 of the decoded pixels and of the label of every image written under root."""
    hashes = {}
    for image in sorted(root.rglob("*.png")):
        label = root / "labels" / image.parent.name / f"{image.stem}.json"
        hashes[image.relative_to(root).as_posix()] = {
            "pixels": hashlib.sha256(read_image(image).tobytes()).hexdigest(),
            "label": hashlib.sha256(label.read_bytes()).hexdigest(),
        }
    return hashes


def render_scenes(root: Path, scenes: list[int]) -> dict[str, dict[str, str]]:
    """Render the crops and the full frame of each scene of the default StillsSpec under root; their hashes."""
    spec = StillsSpec()
    splits = crop_splits(spec)
    for index in scenes:
        assert render_scene(spec, index, root, splits) == spec.crops_per_scene
        assert render_scene(spec, index, root, splits, kind="full") == 1
    return written_hashes(root)


def changed(written: dict[str, dict[str, str]]) -> list[str]:
    """The images whose pixels or label differ from the reference."""
    return [name for name, hashes in written.items() if hashes != REFERENCE["images"][name]]


if __name__ == "__main__":  # python stills_hashes.py ROOT SCENE...: the changed images as JSON
    print(json.dumps(changed(render_scenes(Path(sys.argv[1]), [int(s) for s in sys.argv[2:]]))))
