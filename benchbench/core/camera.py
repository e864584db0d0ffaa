"""The paper's camera: the frame rate and image scale that stand where data says neither."""

from __future__ import annotations

FPS = 30.0
"""Frames per second of the paper's camera: a sequence's rate where its meta or file has none."""
MM_PER_PX = 0.78
"""Millimetres per pixel of the paper's RoI images at the rail head: a still's scale where its label has none."""
