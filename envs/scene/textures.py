"""Procedural, seeded textures (no downloaded assets).

A :class:`TextureSpec` names a generator and a seed; :func:`texture_file` renders it once into a PNG in
the texture cache (pybullet's ``loadTexture`` reads files) and returns the path. Varied, non-repeating
content matters: repeated patterns give ambiguous keypoint matches. Generators draw with OpenCV on numpy
arrays; each takes a ``numpy.random.Generator`` and the side length in pixels.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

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
    root = Path(os.environ.get("VOILA_CACHE", Path.home() / ".cache" / "voila-bench"))
    path = root / "textures"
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
        fd, tmp = tempfile.mkstemp(suffix=".png", dir=path.parent)
        os.close(fd)
        cv2.imwrite(tmp, cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        os.replace(tmp, path)
    return path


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
