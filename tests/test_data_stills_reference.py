"""The default stills keep their pixels and labels, whatever makes generating them faster.

Reference results depend on these pixels, and the cache key (spec and GENERATOR_VERSION) says
nothing of how they were written. support/stills_reference.json holds, for scenes of the default
StillsSpec of every background kind, the SHA-256 of each decoded image (its RGB bytes) and of
each label file as the stills-4 generator wrote them. File bytes may change (PNG compression);
what they decode to may not.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from benchbench.data.labelme import read_image
from benchbench.data.synthetic.params import BACKGROUNDS
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.stills import GENERATOR_VERSION, StillsSpec, crop_splits, render_scene, scene_rng

REFERENCE = json.loads((Path(__file__).parent / "support" / "stills_reference.json").read_text())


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


def test_the_reference_scenes_cover_every_background() -> None:
    spec = StillsSpec()
    kinds = {sample_scene(scene_rng(spec, i), (spec.mm_per_px_min, spec.mm_per_px_max)).background
             for i in REFERENCE["scenes"]}
    assert kinds == set(BACKGROUNDS)


def test_default_stills_decode_to_the_reference_pixels_and_labels(tmp_path: Path) -> None:
    # a new look comes with a new GENERATOR_VERSION and, with it, a new reference
    assert REFERENCE["generator"] == GENERATOR_VERSION
    spec = StillsSpec()
    splits = crop_splits(spec)
    for index in REFERENCE["scenes"]:
        assert render_scene(spec, index, tmp_path, splits) == spec.crops_per_scene
        assert render_scene(spec, index, tmp_path, splits, kind="full") == 1
    written = written_hashes(tmp_path)
    assert sorted(written) == sorted(REFERENCE["images"])
    changed = [name for name, hashes in written.items() if hashes != REFERENCE["images"][name]]
    assert not changed, f"{len(changed)} of {len(written)} stills differ from the reference: {changed}"
