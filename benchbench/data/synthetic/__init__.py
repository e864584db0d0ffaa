"""Procedural renderer of the wheel–rail scene: stills and sequences with exact ground truth."""
