"""The default stills keep their pixels and labels, whatever makes generating them faster.

Reference results depend on these pixels, and the cache key (spec and GENERATOR_VERSION) says
nothing of how they were written. support/stills_reference.json holds, for scenes of the default
StillsSpec of every background kind, the SHA-256 of each decoded image (its RGB bytes) and of
each label file as the stills-4 generator wrote them. File bytes may change (PNG compression);
what they decode to may not.
"""

from __future__ import annotations

from pathlib import Path

from benchbench.data.synthetic.params import BACKGROUNDS
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.stills import GENERATOR_VERSION, StillsSpec, scene_rng

from support.stills_hashes import REFERENCE, changed, render_scenes


def test_the_reference_scenes_cover_every_background() -> None:
    spec = StillsSpec()
    kinds = {sample_scene(scene_rng(spec, i), (spec.mm_per_px_min, spec.mm_per_px_max)).background
             for i in REFERENCE["scenes"]}
    assert kinds == set(BACKGROUNDS)


def test_default_stills_decode_to_the_reference_pixels_and_labels(tmp_path: Path) -> None:
    # a new look comes with a new GENERATOR_VERSION and, with it, a new reference
    assert REFERENCE["generator"] == GENERATOR_VERSION
    written = render_scenes(tmp_path, REFERENCE["scenes"])
    assert sorted(written) == sorted(REFERENCE["images"])
    different = changed(written)
    assert not different, f"{len(different)} of {len(written)} stills differ from the reference: {different}"
