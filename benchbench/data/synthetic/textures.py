"""Ground textures of the track bed, drawn in world millimetres on the ground plane.

Rows of a texture run along the track (Z), columns across it (X). Textures are periodic along Z
with `period_mm`, so sequences can scroll them by any distance travelled.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from benchbench.data.synthetic.geometry import SLEEPER_SPACING_MM

SHIFT = 4
"""Fractional bits of the cv2 drawing calls (sub-texel edges)."""


@dataclass
class GroundTexture:
    """An RGB texture of the ground plane: texel (col, row) is world (x0 + col·mm, z0 + row·mm)."""

    image: np.ndarray
    x0: float
    z0: float
    texel_mm: float
    period_mm: float
    sleeper_phase: float | None = None
    """Z of the first sleeper centre (fastenings go there); None without sleepers."""


class Canvas:
    """Drawing on a texture in world mm, wrapping along Z by the period."""

    def __init__(self, x_range: tuple[float, float], z_length: float, texel_mm: float, base: tuple[int, int, int]):
        self.x0, self.texel = x_range[0], texel_mm
        self.period = z_length
        cols = int(round((x_range[1] - x_range[0]) / texel_mm))
        rows = int(round(z_length / texel_mm))
        self.image = np.empty((rows, cols, 3), dtype=np.uint8)
        # one row broadcast from a colour, then copied down: many times faster than broadcasting all rows
        self.image[0] = base
        self.image[1:] = self.image[0]
        self.sleeper_phase: float | None = None

    def to_texel(self, xz: np.ndarray) -> np.ndarray:
        """World (X, Z) (..., 2) to fixed-point texel coordinates for cv2 drawing."""
        xz = np.asarray(xz, dtype=np.float64)
        u = (xz[..., 0] - self.x0) / self.texel
        v = xz[..., 1] / self.texel
        return np.round(np.stack([u, v], axis=-1) * (1 << SHIFT)).astype(np.int32)

    def polygons(self, polys: np.ndarray, colour: tuple[int, int, int]) -> None:
        """Fill polygons (N, K, 2) in world (X, Z), repeated one period before and after for the wrap."""
        for moved in self._wrapped(polys):
            cv2.fillPoly(self.image, list(self.to_texel(moved)), colour, cv2.LINE_AA, SHIFT)

    def outlines(self, polys: np.ndarray, colour: tuple[int, int, int], thickness: int = 1) -> None:
        """Draw polygon outlines (N, K, 2) in world (X, Z), wrapped like `polygons`."""
        for moved in self._wrapped(polys):
            cv2.polylines(self.image, list(self.to_texel(moved)), True, colour, thickness, cv2.LINE_AA, SHIFT)

    def _wrapped(self, polys: np.ndarray) -> list[np.ndarray]:
        """The polygons, plus copies one period away of those that cross an end of the texture."""
        if len(polys) == 0:
            return []
        out = [polys]
        z = polys[..., 1]
        low, high = polys[z.min(axis=1) < 0], polys[z.max(axis=1) > self.period]
        if len(low):
            out.append(low + np.array([0.0, self.period]))
        if len(high):
            out.append(high - np.array([0.0, self.period]))
        return out

    def finish(self) -> GroundTexture:
        """The texture drawn so far."""
        return GroundTexture(self.image, self.x0, 0.0, self.texel, self.period, self.sleeper_phase)


def _blobs(rng: np.random.Generator, centres: np.ndarray, radius: np.ndarray, vertices: int, jag: float) -> np.ndarray:
    """Irregular convex-ish polygons (N, vertices, 2) around centres with mean radius `radius`."""
    n = len(centres)
    angles = np.sort(rng.uniform(0, 2 * np.pi, (n, vertices)), axis=1)
    radii = radius[:, None] * rng.uniform(1 - jag, 1 + jag, (n, vertices))
    return centres[:, None, :] + np.stack([np.cos(angles) * radii, np.sin(angles) * radii], axis=-1)


def _tone(rng: np.random.Generator, base: np.ndarray, spread: float, n: int) -> np.ndarray:
    """n colours (uint8) scattered around a base RGB."""
    common = rng.uniform(-spread, spread, (n, 1))
    return np.clip(base + common + rng.uniform(-spread / 3, spread / 3, (n, 3)), 0, 255).astype(np.uint8)


def ballast(canvas: Canvas, rng: np.random.Generator, density: float = 1.0, stone_mm: float = 22.0) -> None:
    """Crushed stones of several tones, each with a dark rim (the gaps between stones)."""
    cols, rows = canvas.image.shape[1], canvas.image.shape[0]
    area = cols * rows * canvas.texel**2
    n = int(density * area / (1.7 * stone_mm) ** 2)
    centres = np.stack([canvas.x0 + rng.uniform(0, cols * canvas.texel, n), rng.uniform(0, canvas.period, n)], axis=1)
    radius = stone_mm * rng.uniform(0.6, 1.4, n)
    polys = _blobs(rng, centres, radius, 6, 0.35)
    base = np.array(rng.choice([(120, 112, 104), (140, 132, 120), (98, 92, 88), (150, 120, 95)]), dtype=float)
    tones = _tone(rng, base, 40, 8)
    groups = rng.integers(0, len(tones), n)
    for g, tone in enumerate(tones):
        chosen = polys[groups == g]
        canvas.polygons(chosen, tuple(int(c) for c in tone))
        canvas.outlines(chosen, tuple(int(c * 0.45) for c in tone))
    # small bright facets where stones catch the light
    facets = _blobs(rng, centres[: n // 3] + rng.normal(0, stone_mm * 0.3, (n // 3, 2)), radius[: n // 3] * 0.35, 4, 0.3)
    canvas.polygons(facets, tuple(int(min(255, c * 1.35)) for c in base))


def sleepers(canvas: Canvas, rng: np.random.Generator, kind: str, length_mm: float = 2600.0) -> None:
    """Concrete or wooden sleepers across the track every SLEEPER_SPACING_MM, partly covered by stones."""
    phase = rng.uniform(0, SLEEPER_SPACING_MM)
    canvas.sleeper_phase = float(phase)
    width = 260.0 if kind == "concrete" else 240.0
    centre_x = -717.5  # the track centre line, half the 1435 mm gauge inside the observed rail
    zs = np.arange(phase, canvas.period, SLEEPER_SPACING_MM)
    if kind == "concrete":
        base = np.array(rng.choice([(170, 168, 160), (150, 150, 146), (185, 178, 165)]), dtype=float)
    else:
        base = np.array(rng.choice([(86, 62, 44), (70, 56, 46), (105, 82, 60)]), dtype=float)
    tones = _tone(rng, base, 18, len(zs))
    for z, tone in zip(zs, tones):
        x0, x1 = centre_x - length_mm / 2, centre_x + length_mm / 2
        quad = np.array([[[x0, z - width / 2], [x1, z - width / 2], [x1, z + width / 2], [x0, z + width / 2]]])
        canvas.polygons(quad, tuple(int(c) for c in tone))
        if kind == "wood":
            # grain along the sleeper and cracks
            for _ in range(10):
                zz = z + rng.uniform(-width / 2, width / 2)
                line = np.array([[[x0, zz], [x1, zz + rng.normal(0, 4)]]])
                canvas.outlines(line, tuple(int(c * rng.uniform(0.6, 0.85)) for c in tone))
        else:
            edge = np.array([[[x0, z + width / 2 - 25], [x1, z + width / 2 - 25], [x1, z + width / 2], [x0, z + width / 2]]])
            canvas.polygons(edge, tuple(int(c * 0.8) for c in tone))
    # stones spilled over the sleepers
    n = int(len(zs) * 60)
    centres = np.stack([rng.uniform(canvas.x0, canvas.x0 + canvas.image.shape[1] * canvas.texel, n),
                        rng.choice(zs, n) + rng.choice([-1, 1], n) * rng.uniform(width * 0.35, width * 0.6, n)], axis=1)
    stones = _blobs(rng, centres, rng.uniform(10, 24, n), 6, 0.35)
    canvas.polygons(stones, tuple(int(c) for c in _tone(rng, np.array([125.0, 118, 108]), 20, 1)[0]))


def concrete(canvas: Canvas, rng: np.random.Generator, base: tuple[int, int, int], stains: int = 60) -> None:
    """A concrete surface: cloudy stains, oil spots and expansion joints across the track."""
    rows, cols = canvas.image.shape[:2]
    small = rng.normal(0, 1, (max(2, rows // 40), max(2, cols // 40), 1)).astype(np.float32)
    cloud = cv2.resize(cv2.GaussianBlur(small, (0, 0), 1.2), (cols, rows), interpolation=cv2.INTER_CUBIC)
    grain = rng.normal(0, 6, (rows, cols, 1)).astype(np.float32)
    # base · (1 + 0.12 · cloud) + grain, clipped to 0..255: one channel at a time, since numpy
    # broadcasting the three channels runs a loop of three per texel, several times slower
    shade = 1 + 0.12 * cloud
    surface = np.empty((rows, cols, 3), dtype=np.float32)
    for channel, value in enumerate(np.asarray(base, np.float32)):
        np.multiply(value, shade, out=surface[..., channel])
        surface[..., channel] += grain[..., 0]
    canvas.image[:] = np.clip(surface, 0, 255, out=surface).astype(np.uint8)
    centres = np.stack([rng.uniform(canvas.x0, canvas.x0 + cols * canvas.texel, stains), rng.uniform(0, canvas.period, stains)], 1)
    spots = _blobs(rng, centres, rng.uniform(30, 220, stains), 10, 0.4)
    for spot, dark in zip(spots, rng.uniform(0.55, 0.9, stains)):
        canvas.polygons(spot[None], tuple(int(c * dark) for c in base))
    for z in np.arange(rng.uniform(0, 1500), canvas.period, 1500.0):
        joint = np.array([[[canvas.x0, z], [canvas.x0 + cols * canvas.texel, z]]])
        canvas.outlines(joint, tuple(int(c * 0.5) for c in base), 2)


def painted_lines(canvas: Canvas, rng: np.random.Generator, count: int) -> None:
    """Yellow or white safety lines along the track on a workshop floor."""
    for _ in range(count):
        x = rng.uniform(-1500, 1500)
        if -250 < x < 250:
            x += 500 * np.sign(x + 1e-3)
        w = rng.uniform(50, 120)
        colour = tuple(int(c) for c in rng.choice([(200, 170, 40), (215, 210, 200)]))
        line = np.array([[[x, -canvas.period], [x + w, -canvas.period], [x + w, 2 * canvas.period], [x, 2 * canvas.period]]])
        cv2.fillPoly(canvas.image, list(canvas.to_texel(line)), colour, cv2.LINE_AA, SHIFT)


def groove(canvas: Canvas, x_from: float, x_to: float, colour: tuple[int, int, int]) -> None:
    """A strip along the whole track, e.g. the dark flangeway of rails embedded in a floor."""
    strip = np.array([[[x_from, -canvas.period], [x_to, -canvas.period], [x_to, 2 * canvas.period], [x_from, 2 * canvas.period]]])
    cv2.fillPoly(canvas.image, list(canvas.to_texel(strip)), colour, cv2.LINE_AA, SHIFT)


def vegetation(canvas: Canvas, rng: np.random.Generator, cover: float) -> None:
    """Green and dry patches of weeds between the stones."""
    cols = canvas.image.shape[1]
    n = int(cover * 400)
    centres = np.stack([rng.uniform(canvas.x0, canvas.x0 + cols * canvas.texel, n), rng.uniform(0, canvas.period, n)], 1)
    patches = _blobs(rng, centres, rng.uniform(40, 200, n), 12, 0.5)
    greens = _tone(rng, np.array([70.0, 105, 45]), 35, 6)
    groups = rng.integers(0, len(greens), n)
    for g, tone in enumerate(greens):
        canvas.polygons(patches[groups == g], tuple(int(c) for c in tone))
    leaves = _blobs(rng, centres.repeat(6, 0) + rng.normal(0, 80, (6 * n, 2)), rng.uniform(6, 20, 6 * n), 5, 0.5)
    canvas.polygons(leaves, tuple(int(c) for c in _tone(rng, np.array([95.0, 140, 60]), 30, 1)[0]))


def ground_texture(kind: str, rng: np.random.Generator, texel_mm: float = 4.0,
                   x_range: tuple[float, float] = (-1900.0, 1900.0)) -> GroundTexture:
    """The track bed of one background kind (see params.BACKGROUNDS), one period long."""
    period = 10 * SLEEPER_SPACING_MM
    if kind in ("workshop", "slab"):
        base = (150, 148, 142) if kind == "workshop" else (128, 126, 122)
        canvas = Canvas(x_range, period, texel_mm, base)
        concrete(canvas, rng, base)
        if kind == "workshop":
            painted_lines(canvas, rng, int(rng.integers(1, 4)))
            groove(canvas, -55.0, 0.0, (40, 38, 36))
            groove(canvas, -1435.0 - 55.0, -1435.0, (40, 38, 36))
        else:
            for z in np.arange(rng.uniform(0, 650), period, 650.0):
                pads = np.array([[[-120.0, z - 90], [200.0, z - 90], [200.0, z + 90], [-120.0, z + 90]]])
                canvas.polygons(pads, (92, 90, 88))
        return canvas.finish()
    canvas = Canvas(x_range, period, texel_mm, (70, 64, 58))
    ballast(canvas, rng, density=1.0)
    sleeper_kind = "wood" if kind in ("ballast_wood", "crossing") or (kind == "vegetation" and rng.random() < 0.5) else "concrete"
    sleepers(canvas, rng, sleeper_kind, length_mm=2600.0 if kind != "switch" else 3400.0)
    if kind == "vegetation":
        vegetation(canvas, rng, cover=rng.uniform(0.5, 1.5))
    elif rng.random() < 0.25:
        vegetation(canvas, rng, cover=rng.uniform(0.05, 0.3))
    return canvas.finish()
