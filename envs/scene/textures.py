"""Procedural, seeded textures (no downloaded assets).

A :class:`TextureSpec` names a generator and a seed; :func:`texture_file` renders it once into a PNG in
the texture cache (pybullet's ``loadTexture`` reads files) and returns the path. Varied, non-repeating
content matters: repeated patterns give ambiguous keypoint matches. Generators draw with OpenCV on numpy
arrays; each takes a ``numpy.random.Generator`` and the side length in pixels.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from core.atomic import atomic_path
from core.cache import cache_root

GENERATORS: dict[str, Callable[[np.random.Generator, int], np.ndarray]] = {}


@dataclasses.dataclass(frozen=True)
class TextureSpec:
    """A procedural texture: generator name, seed and side length [px]."""

    kind: str
    seed: int
    size_px: int = 256


def register(kind: str):
    """Decorator: add a generator ``fn(rng, size_px) -> uint8 [size, size, 3] (RGB)`` under ``kind``."""

    def wrap(fn):
        GENERATORS[kind] = fn
        return fn

    return wrap


def cache_dir() -> Path:
    """Where rendered textures live: ``$VOILA_CACHE/textures`` (default ``~/.cache/voila-bench``)."""
    path = cache_root() / "textures"
    path.mkdir(parents=True, exist_ok=True)
    return path


def make(spec: TextureSpec) -> np.ndarray:
    """Render ``spec`` to an RGB uint8 array [size, size, 3]."""
    if spec.kind not in GENERATORS:
        raise KeyError(f"unknown texture kind {spec.kind!r}; known: {', '.join(sorted(GENERATORS))}")
    rng = np.random.default_rng([spec.seed, int(hashlib.sha1(spec.kind.encode()).hexdigest()[:8], 16)])
    image = GENERATORS[spec.kind](rng, spec.size_px)
    assert image.shape == (spec.size_px, spec.size_px, 3) and image.dtype == np.uint8, spec
    return image


def texture_file(spec: TextureSpec) -> Path:
    """PNG file of ``spec`` in the cache, rendered on first use (atomic write, safe across processes)."""
    version = _generator_version(spec.kind)
    path = cache_dir() / f"{spec.kind}-{spec.seed}-{spec.size_px}-{version}.png"
    if not path.exists():
        image = make(spec)
        with atomic_path(path) as tmp:  # safe across processes rendering the same texture
            cv2.imwrite(str(tmp), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    return path


@functools.cache
def _generator_version(kind: str) -> str:
    """Short hash of the generator's code, so editing a generator invalidates its cached files."""
    import inspect

    source = inspect.getsource(GENERATORS[kind]) if kind in GENERATORS else kind
    return hashlib.sha1(source.encode()).hexdigest()[:8]


# --------------------------------------------------------------------------------------------------
# Shared drawing helpers for generators
# --------------------------------------------------------------------------------------------------
def noise(rng: np.random.Generator, size_px: int, octaves: int = 4, base: float = 128.0, contrast: float = 60.0
          ) -> np.ndarray:
    """Multi-octave value noise, float32 [size, size]: non-repeating grain for surfaces."""
    out = np.zeros((size_px, size_px), np.float32)
    amplitude = 1.0
    for octave in range(octaves):
        cells = 2 ** (octave + 2)
        grid = rng.standard_normal((cells, cells)).astype(np.float32)
        out += amplitude * cv2.resize(grid, (size_px, size_px), interpolation=cv2.INTER_CUBIC)
        amplitude *= 0.55
    out = (out - out.mean()) / (out.std() + 1e-6)
    return base + contrast * out


def random_colour(rng: np.random.Generator, low: int = 30, high: int = 230) -> tuple[int, int, int]:
    return tuple(int(c) for c in rng.integers(low, high, size=3))


def scribble_text(image: np.ndarray, rng: np.random.Generator, n: int, scale: float = 0.5) -> None:
    """Random letters and digits at random places: distinctive corners for keypoint detectors."""
    size = image.shape[0]
    letters = "ABCDEFGHJKLMNPQRSTUVWXYZ0123456789"
    for _ in range(n):
        text = "".join(rng.choice(list(letters), size=int(rng.integers(2, 6))))
        org = (int(rng.integers(0, size * 0.8)), int(rng.integers(size * 0.1, size)))
        cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale * rng.uniform(0.6, 1.6),
                    random_colour(rng, 0, 255), int(rng.integers(1, 3)), cv2.LINE_AA)


def to_rgb(gray_or_rgb: np.ndarray) -> np.ndarray:
    array = np.clip(gray_or_rgb, 0, 255).astype(np.uint8)
    return np.repeat(array[..., None], 3, axis=2) if array.ndim == 2 else array


@register("solid_noise")
def _solid_noise(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """A coloured, grainy surface (generic fallback)."""
    colour = np.array(random_colour(rng), np.float32)
    grain = noise(rng, size_px, base=0.0, contrast=1.0)[..., None]
    return to_rgb(colour[None, None, :] * (1.0 + 0.25 * grain))


@register("poster")
def _poster(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """A poster or sign: coloured blocks, circles and text, all seeded (no two alike)."""
    image = np.full((size_px, size_px, 3), random_colour(rng, 150, 255), np.uint8)
    for _ in range(int(rng.integers(3, 9))):
        p0 = rng.integers(0, size_px, 2)
        p1 = p0 + rng.integers(size_px // 10, size_px // 2, 2)
        cv2.rectangle(image, tuple(int(v) for v in p0), tuple(int(v) for v in p1), random_colour(rng), -1)
    for _ in range(int(rng.integers(1, 5))):
        centre = tuple(int(v) for v in rng.integers(0, size_px, 2))
        cv2.circle(image, centre, int(rng.integers(size_px // 20, size_px // 5)), random_colour(rng), -1)
    scribble_text(image, rng, int(rng.integers(3, 8)), scale=size_px / 256)
    return image


# --------------------------------------------------------------------------------------------------
# Street textures (road tracks)
# --------------------------------------------------------------------------------------------------
@register("asphalt")
def _asphalt(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Grey asphalt with grain, tar-sealed cracks, patches, a manhole and road paint: every segment unique.

    (A fainter grain, tried to lower the unrelated-frame density, cut the keypoints by a third and the
    retrieval with them: README diagnostics table.)
    """
    grey = rng.uniform(70, 110)
    image = to_rgb(noise(rng, size_px, octaves=5, base=grey, contrast=14.0))
    image = image.astype(np.int16) + rng.integers(-12, 13, size=(size_px, size_px, 1))  # fine grit
    image = np.clip(image, 0, 255).astype(np.uint8)
    for _ in range(int(rng.integers(1, 4))):  # repair patches, darker or lighter
        p0 = rng.integers(0, size_px, 2)
        p1 = p0 + rng.integers(size_px // 20, size_px // 8, 2)
        shade = int(grey + rng.choice([-25, 20]))
        cv2.rectangle(image, tuple(int(v) for v in p0), tuple(int(v) for v in p1), (shade,) * 3, -1)
    for _ in range(int(rng.integers(3, 8))):  # cracks: random polylines
        points = np.cumsum(rng.normal(0, size_px / 14, size=(int(rng.integers(4, 9)), 2)), axis=0)
        points += rng.uniform(0, size_px, 2)
        cv2.polylines(image, [points.astype(np.int32)], False, (25, 25, 25), int(rng.integers(1, 3)), cv2.LINE_AA)
    if rng.random() < 0.5:
        centre = tuple(int(v) for v in rng.integers(size_px // 5, 4 * size_px // 5, 2))
        cv2.circle(image, centre, size_px // 14, (45, 45, 48), -1)
        cv2.circle(image, centre, size_px // 14, (120, 120, 120), 2)
    if rng.random() < 0.6:  # worn road paint: a word, a number or an arrow, as on real streets
        paint = tuple(int(c) for c in rng.uniform(170, 235) * np.array([1.0, 1.0, rng.uniform(0.6, 1.0)]))
        org = (int(rng.integers(0, size_px // 2)), int(rng.integers(size_px // 4, size_px)))
        if rng.random() < 0.5:
            word = str(rng.choice(["SLOW", "STOP", "BUS", "XING", "KEEP", "ONLY", "AHEAD", "20", "30", "PED"]))
            cv2.putText(image, word, org, cv2.FONT_HERSHEY_SIMPLEX, size_px / 160 * rng.uniform(0.7, 1.3), paint,
                        max(1, size_px // 64), cv2.LINE_AA)
        else:
            tip = (org[0] + int(rng.integers(size_px // 6, size_px // 2)), org[1] - int(rng.integers(-20, 20)))
            cv2.arrowedLine(image, org, tip, paint, max(1, size_px // 48), cv2.LINE_AA, tipLength=0.35)
    return image


@register("grass")
def _grass(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Lawn: green noise with darker and dry patches."""
    base = np.array([70, 120, 50], np.float32) * rng.uniform(0.8, 1.15)
    light = noise(rng, size_px, octaves=5, base=1.0, contrast=0.22)[..., None]
    image = base[None, None, :] * light
    for _ in range(int(rng.integers(3, 9))):
        centre = tuple(int(v) for v in rng.integers(0, size_px, 2))
        cv2.circle(image, centre, int(rng.integers(size_px // 30, size_px // 8)),
                   tuple(float(c) for c in rng.uniform([90, 95, 40], [150, 140, 80])), -1)
    return to_rgb(image)


@register("pavers")
def _pavers(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Sidewalk slabs of slightly varying tone with dark joints and stains."""
    image = np.zeros((size_px, size_px, 3), np.uint8)
    n = int(rng.integers(3, 7))
    step = size_px / n
    for i in range(n):
        for j in range(n):
            tone = int(rng.uniform(150, 200))
            p0 = (int(j * step) + 1, int(i * step) + 1)
            p1 = (int((j + 1) * step) - 2, int((i + 1) * step) - 2)
            cv2.rectangle(image, p0, p1, (tone, tone - 3, tone - 8), -1)
    grain = noise(rng, size_px, base=0.0, contrast=10.0)[..., None]
    image = np.clip(image.astype(np.float32) + grain, 0, 255)
    for _ in range(int(rng.integers(1, 5))):
        centre = tuple(int(v) for v in rng.integers(0, size_px, 2))
        cv2.circle(image, centre, int(rng.integers(3, size_px // 10)), (110, 105, 100), -1)
    return to_rgb(image)


@register("facade")
def _facade(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """A house front: siding colour, windows with frames, a door, a house number, a roof band."""
    wall = random_colour(rng, 90, 235)
    image = np.full((size_px, size_px, 3), wall, np.uint8)
    siding = rng.integers(8, 20)
    for y in range(0, size_px, int(siding)):  # horizontal siding boards
        cv2.line(image, (0, y), (size_px, y), tuple(int(c * 0.85) for c in wall), 1)
    roof = random_colour(rng, 30, 120)
    cv2.rectangle(image, (0, 0), (size_px, int(size_px * rng.uniform(0.08, 0.2))), roof, -1)
    cols, rows = int(rng.integers(2, 5)), int(rng.integers(1, 3))
    for r in range(rows):
        for c in range(cols):
            if rng.random() < 0.15:
                continue
            w, h = size_px / (cols * 2.2), size_px / (rows * 3.2)
            x0 = (c + 0.5) * size_px / cols - w / 2 + rng.uniform(-4, 4)
            y0 = size_px * 0.28 + r * size_px * 0.3
            glass = random_colour(rng, 20, 110)
            cv2.rectangle(image, (int(x0), int(y0)), (int(x0 + w), int(y0 + h)), glass, -1)
            cv2.rectangle(image, (int(x0), int(y0)), (int(x0 + w), int(y0 + h)), (240, 240, 235), 2)
            cv2.line(image, (int(x0 + w / 2), int(y0)), (int(x0 + w / 2), int(y0 + h)), (240, 240, 235), 1)
    door_x = int(rng.uniform(0.1, 0.75) * size_px)
    cv2.rectangle(image, (door_x, int(size_px * 0.68)), (door_x + size_px // 8, size_px), random_colour(rng, 20, 160), -1)
    cv2.putText(image, str(int(rng.integers(1, 999))), (door_x, int(size_px * 0.64)), cv2.FONT_HERSHEY_SIMPLEX,
                size_px / 400, (20, 20, 20), 2, cv2.LINE_AA)
    grain = noise(rng, size_px, base=0.0, contrast=8.0)[..., None]
    return to_rgb(image.astype(np.float32) + grain)


@register("fence")
def _fence(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Wooden or painted pickets with gaps and weathering."""
    colour = np.array(random_colour(rng, 90, 240), np.float32)
    image = np.full((size_px, size_px, 3), (60, 70, 55), np.float32)  # what shows through the gaps
    x = 0
    while x < size_px:
        width = int(rng.integers(size_px // 24, size_px // 10))
        shade = colour * rng.uniform(0.75, 1.1)
        cv2.rectangle(image, (x, int(rng.integers(0, size_px // 10))), (x + width, size_px), tuple(float(s) for s in shade), -1)
        x += width + int(rng.integers(2, size_px // 30 + 3))
    cv2.rectangle(image, (0, size_px // 4), (size_px, size_px // 4 + size_px // 20), tuple(float(c) for c in colour * 0.7), -1)
    grain = noise(rng, size_px, base=0.0, contrast=12.0)[..., None]
    return to_rgb(image + grain)


@register("foliage")
def _foliage(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Tree crown: dark and light green blobs."""
    image = np.full((size_px, size_px, 3), rng.uniform([30, 70, 25], [60, 110, 45]), np.float32)
    for _ in range(int(rng.integers(60, 140))):
        centre = tuple(int(v) for v in rng.integers(0, size_px, 2))
        tone = rng.uniform([25, 60, 20], [120, 170, 70])
        cv2.circle(image, centre, int(rng.integers(2, size_px // 14)), tuple(float(t) for t in tone), -1)
    return to_rgb(image)


@register("bark")
def _bark(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Brown bark with vertical furrows."""
    base = rng.uniform([80, 55, 35], [120, 85, 55])
    stripes = cv2.resize(rng.standard_normal((1, 24)).astype(np.float32), (size_px, size_px),
                         interpolation=cv2.INTER_CUBIC)
    light = 1.0 + 0.2 * stripes[..., None] + 0.1 * noise(rng, size_px, base=0.0, contrast=1.0)[..., None]
    return to_rgb(base[None, None, :] * light)


@register("car_glass")
def _car_glass(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Car cabin: tinted windows with pillars and a roof colour band."""
    body = random_colour(rng, 30, 230)
    image = np.full((size_px, size_px, 3), body, np.uint8)
    glass = random_colour(rng, 10, 70)
    n = int(rng.integers(2, 4))
    for i in range(n):
        x0 = int(i * size_px / n + size_px * 0.04)
        x1 = int((i + 1) * size_px / n - size_px * 0.04)
        cv2.rectangle(image, (x0, int(size_px * 0.2)), (x1, int(size_px * 0.92)), glass, -1)
        cv2.line(image, (x0, int(size_px * 0.3)), (x1, int(size_px * 0.5)), (200, 200, 210), 1, cv2.LINE_AA)
    return image
