"""Procedural hallway textures (carpet, walls with skirting, doors, boards, windows, furniture).

Registered into :mod:`envs.scene.textures` on import. Every generator is seeded, so no two wall
segments, doors or posters are alike (repeated patterns give ambiguous keypoint matches). Wall textures
carry detail in their lower quarter (skirting boards with scuffs, outlets, vents, low stickers): the
0.24 m robot camera sees mostly that band, the 1.22 m phone sees all of it, and the VOILA reward matches
keypoints between the two. Image rows run top (ceiling side) to bottom (floor side) of the face.
"""

from __future__ import annotations

import cv2
import numpy as np

from envs.scene.textures import noise, random_colour, register, scribble_text, to_rgb

# wall palettes per floor: the other floor looks different (cool concrete vs warm paint)
_WALL_PALETTES = {
    "hall_wall": ((205, 195, 170), (225, 215, 190), (180, 185, 200)),
    "hall_wall_alt": ((150, 160, 165), (120, 130, 140), (170, 165, 150)),
}
_CARPETS = {
    "hall_carpet": ((95, 85, 120), (70, 90, 110), (110, 80, 70)),
    "hall_carpet_alt": ((60, 70, 60), (80, 75, 60), (55, 55, 70)),
}


def _pt(x: float, y: float) -> tuple[int, int]:
    return int(x), int(y)


def _grain(rng: np.random.Generator, size_px: int, colour, contrast: float) -> np.ndarray:
    """A coloured surface with multi-octave grain, float32 [size, size, 3]."""
    grain = noise(rng, size_px, base=0.0, contrast=1.0)[..., None]
    return np.asarray(colour, np.float32)[None, None, :] * (1.0 + contrast * grain)


def _carpet(palettes):
    def generate(rng: np.random.Generator, size_px: int) -> np.ndarray:
        base = palettes[int(rng.integers(len(palettes)))]
        image = _grain(rng, size_px, base, 0.18)
        # fleck: per-pixel fibre noise plus a few darker stains and lighter worn patches
        image += rng.normal(0, 14, image.shape).astype(np.float32)
        for _ in range(int(rng.integers(6, 14))):
            centre = _pt(*rng.integers(0, size_px, 2))
            axes = _pt(*rng.integers(size_px // 40, size_px // 8, 2))
            shade = float(rng.uniform(-40, 35))
            overlay = np.zeros_like(image)
            cv2.ellipse(overlay, centre, axes, float(rng.uniform(0, 180)), 0, 360, (shade, shade, shade), -1)
            image += cv2.GaussianBlur(overlay, (0, 0), size_px / 80)
        # a sparse geometric weave (office carpet tiles), random phase so tiles differ
        period = int(rng.integers(size_px // 10, size_px // 5))
        phase = int(rng.integers(period))
        accent = np.asarray(random_colour(rng, 40, 200), np.float32)
        for k in range(phase, size_px, period):
            image[k: k + 2, :, :] = 0.6 * image[k: k + 2, :, :] + 0.4 * accent
        return to_rgb(image)

    return generate


register("hall_carpet")(_carpet(_CARPETS["hall_carpet"]))
register("hall_carpet_alt")(_carpet(_CARPETS["hall_carpet_alt"]))


def _skirting(image: np.ndarray, rng: np.random.Generator, height_px: int) -> None:
    """Skirting board along the bottom rows with scuffs and marks (what the 0.24 m camera sees)."""
    size = image.shape[0]
    colour = random_colour(rng, 30, 120)
    cv2.rectangle(image, (0, size - height_px), (size, size), colour, -1)
    cv2.line(image, (0, size - height_px), (size, size - height_px), tuple(min(255, c + 60) for c in colour), 2)
    for _ in range(int(rng.integers(8, 20))):  # scuffs: short dark/light strokes of varied angle
        x = int(rng.integers(0, size))
        y = int(rng.integers(size - height_px, size))
        length = int(rng.integers(4, 18))
        angle = rng.uniform(-0.6, 0.6)
        end = _pt(x + length * np.cos(angle), y + length * np.sin(angle))
        cv2.line(image, (x, y), end, random_colour(rng, 0, 255), int(rng.integers(1, 3)))


def _low_features(image: np.ndarray, rng: np.random.Generator) -> None:
    """Outlets, vents, stickers and scuffs in the lowest quarter of the wall."""
    size = image.shape[0]
    for _ in range(int(rng.integers(3, 7))):
        kind = int(rng.integers(4))
        x = int(rng.integers(0, size - size // 8))
        y = int(rng.integers(int(size * 0.72), int(size * 0.9)))
        if kind == 0:  # power outlet: plate with two slots
            w, h = size // 18, size // 12
            cv2.rectangle(image, (x, y), (x + w, y + h), (235, 235, 225), -1)
            cv2.rectangle(image, (x, y), (x + w, y + h), (90, 90, 90), 1)
            cv2.circle(image, (x + w // 2, y + h // 3), max(1, w // 6), (40, 40, 40), -1)
            cv2.circle(image, (x + w // 2, y + 2 * h // 3), max(1, w // 6), (40, 40, 40), -1)
        elif kind == 1:  # floor vent: slatted grille
            w, h = int(rng.integers(size // 10, size // 5)), size // 14
            cv2.rectangle(image, (x, y), (x + w, y + h), (170, 170, 175), -1)
            for k in range(y + 2, y + h, 3):
                cv2.line(image, (x + 2, k), (x + w - 2, k), (60, 60, 65), 1)
        elif kind == 2:  # low sticker / sign with text
            w, h = int(rng.integers(size // 12, size // 6)), int(rng.integers(size // 16, size // 9))
            cv2.rectangle(image, (x, y), (x + w, y + h), random_colour(rng, 60, 255), -1)
            label = "".join(rng.choice(list("ABCDEFGHKLMNPRSTX0123456789"), size=3))
            cv2.putText(image, label, (x + 2, y + h - 3), cv2.FONT_HERSHEY_SIMPLEX, size / 900,
                        random_colour(rng, 0, 90), 1, cv2.LINE_AA)
        else:  # scuff cluster / chair-bumper marks
            for _ in range(int(rng.integers(3, 8))):
                p0 = _pt(x + rng.integers(0, 30), y + rng.integers(0, 20))
                cv2.line(image, p0, _pt(p0[0] + rng.integers(-12, 12), p0[1] + rng.integers(-4, 4)),
                         random_colour(rng, 20, 110), 1)


def _wall(palette):
    def generate(rng: np.random.Generator, size_px: int) -> np.ndarray:
        base = palette[int(rng.integers(len(palette)))]
        image = to_rgb(_grain(rng, size_px, base, 0.06))
        # chair rail at ~0.9 m of a 2.6 m wall and a two-tone dado below it on some segments
        rail_y = int(size_px * (1 - 0.9 / 2.6))
        if rng.random() < 0.6:
            lower = random_colour(rng, 60, 200)
            image[rail_y:] = (0.5 * image[rail_y:] + 0.5 * np.asarray(lower)).astype(np.uint8)
        cv2.line(image, (0, rail_y), (size_px, rail_y), random_colour(rng, 40, 160), max(2, size_px // 80))
        # eye-level content: room-number plates, framed pictures, fire/exit signs (seeded mix)
        for _ in range(int(rng.integers(1, 4))):
            w = int(rng.integers(size_px // 12, size_px // 4))
            h = int(rng.integers(size_px // 14, size_px // 5))
            x = int(rng.integers(0, size_px - w))
            y = int(rng.integers(int(size_px * 0.2), int(size_px * 0.55)))
            cv2.rectangle(image, (x, y), (x + w, y + h), random_colour(rng), -1)
            cv2.rectangle(image, (x, y), (x + w, y + h), random_colour(rng, 0, 80), 2)
            scribble_text(image[y: y + h, x: x + w], rng, 2, scale=w / 300)
        _low_features(image, rng)
        _skirting(image, rng, max(6, size_px // 22))
        return image

    return generate


register("hall_wall")(_wall(_WALL_PALETTES["hall_wall"]))
register("hall_wall_alt")(_wall(_WALL_PALETTES["hall_wall_alt"]))


@register("hall_door")
def _door(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Door leaf: wood grain, frame, handle, number plate, kick plate and a narrow window."""
    wood = np.asarray(random_colour(rng, 80, 190), np.float32)
    image = _grain(rng, size_px, wood, 0.05)
    stripes = np.sin(np.linspace(0, rng.uniform(20, 60), size_px) + noise(rng, size_px, 2, 0, 2)[:, :1].T)
    image *= (1.0 + 0.06 * stripes[..., None])
    image = to_rgb(image)
    edge = size_px // 14
    cv2.rectangle(image, (0, 0), (size_px - 1, size_px - 1), random_colour(rng, 20, 90), edge)
    kick = int(size_px * 0.88)
    cv2.rectangle(image, (edge, kick), (size_px - edge, size_px - edge), (175, 175, 180), -1)
    cv2.rectangle(image, (edge, kick), (size_px - edge, size_px - edge), (90, 90, 95), 1)
    hx = int(size_px * rng.choice([0.18, 0.78]))
    cv2.rectangle(image, (hx, int(size_px * 0.5)), (hx + size_px // 10, int(size_px * 0.53)), (200, 200, 200), -1)
    if rng.random() < 0.7:
        wx = int(size_px * rng.uniform(0.3, 0.6))
        cv2.rectangle(image, (wx, int(size_px * 0.12)), (wx + size_px // 10, int(size_px * 0.45)), (150, 190, 210), -1)
    plate = f"{int(rng.integers(100, 499))}"
    cv2.putText(image, plate, (int(size_px * 0.35), int(size_px * 0.72)), cv2.FONT_HERSHEY_SIMPLEX,
                size_px / 300, (240, 240, 240), 2, cv2.LINE_AA)
    return image


@register("notice_board")
def _notice_board(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Cork board with pinned sheets of text, photos and coloured pins."""
    image = to_rgb(_grain(rng, size_px, (170, 120, 70), 0.15))
    cv2.rectangle(image, (0, 0), (size_px - 1, size_px - 1), random_colour(rng, 30, 120), size_px // 20)
    for _ in range(int(rng.integers(4, 9))):
        w, h = (int(v) for v in rng.integers(size_px // 8, size_px // 3, 2))
        x, y = (int(v) for v in rng.integers(size_px // 20, size_px - size_px // 20 - max(w, h), 2))
        cv2.rectangle(image, (x, y), (x + w, y + h), random_colour(rng, 170, 255), -1)
        scribble_text(image[y: y + h, x: x + w], rng, int(rng.integers(2, 5)), scale=w / 400)
        cv2.circle(image, (x + w // 2, y + 4), max(2, size_px // 80), random_colour(rng, 0, 255), -1)
    return image


@register("hall_window")
def _window(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Window: sky gradient, trees/buildings outside, mullions."""
    top = np.asarray(random_colour(rng, 150, 240), np.float32)
    bottom = np.asarray(random_colour(rng, 60, 160), np.float32)
    t = np.linspace(0, 1, size_px, dtype=np.float32)[:, None, None]
    image = to_rgb(np.broadcast_to(top * (1 - t) + bottom * t, (size_px, size_px, 3)).copy())
    for _ in range(int(rng.integers(4, 10))):  # outside shapes: tree crowns and building blocks
        x = int(rng.integers(0, size_px))
        if rng.random() < 0.5:
            cv2.circle(image, (x, int(size_px * rng.uniform(0.4, 0.8))), int(rng.integers(size_px // 12, size_px // 5)),
                       random_colour(rng, 20, 120), -1)
        else:
            w = int(rng.integers(size_px // 10, size_px // 3))
            cv2.rectangle(image, (x, int(size_px * rng.uniform(0.3, 0.6))), (x + w, size_px), random_colour(rng), -1)
    frame = random_colour(rng, 180, 250)
    n = int(rng.integers(2, 5))
    for k in range(n + 1):
        x = int(k * (size_px - 1) / n)
        cv2.line(image, (x, 0), (x, size_px), frame, size_px // 40)
    cv2.line(image, (0, size_px // 2), (size_px, size_px // 2), frame, size_px // 40)
    cv2.rectangle(image, (0, 0), (size_px - 1, size_px - 1), frame, size_px // 25)
    return image


@register("whiteboard")
def _whiteboard(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Standing whiteboard: marker diagrams and text on white, aluminium frame, legs at the bottom."""
    image = np.full((size_px, size_px, 3), 245, np.uint8)
    board_bottom = int(size_px * 0.62)
    image[board_bottom:] = random_colour(rng, 60, 140)  # space between the legs (seen through)
    for x in (size_px // 10, size_px - size_px // 10):
        cv2.rectangle(image, (x - 3, board_bottom), (x + 3, size_px), (120, 120, 125), -1)
    cv2.line(image, (0, size_px - 6), (size_px, size_px - 6), (90, 90, 95), 4)
    cv2.rectangle(image, (0, 0), (size_px - 1, board_bottom), (170, 170, 175), size_px // 40)
    for _ in range(int(rng.integers(3, 8))):
        colour = [(20, 20, 160), (160, 20, 20), (20, 120, 20), (20, 20, 20)][int(rng.integers(4))]
        pts = rng.integers([10, 10], [size_px - 10, board_bottom - 10], size=(int(rng.integers(2, 6)), 2))
        cv2.polylines(image, [pts.astype(np.int32)], bool(rng.random() < 0.5), colour, 2, cv2.LINE_AA)
    scribble_text(image[: board_bottom], rng, int(rng.integers(3, 7)), scale=size_px / 400)
    return image


def _furniture(base_low: int, base_high: int, contrast: float):
    def generate(rng: np.random.Generator, size_px: int) -> np.ndarray:
        image = to_rgb(_grain(rng, size_px, random_colour(rng, base_low, base_high), contrast))
        for _ in range(int(rng.integers(2, 6))):  # seams, labels, stains, stickers
            p0 = rng.integers(0, size_px, 2)
            p1 = p0 + rng.integers(size_px // 12, size_px // 3, 2)
            if rng.random() < 0.5:
                cv2.rectangle(image, _pt(*p0), _pt(*p1), random_colour(rng), -1)
            else:
                cv2.line(image, _pt(*p0), _pt(*p1), random_colour(rng, 0, 100), int(rng.integers(1, 4)))
        scribble_text(image, rng, int(rng.integers(0, 3)), scale=size_px / 300)
        return image

    return generate


register("hall_wood")(_furniture(90, 200, 0.12))  # benches, tables
register("hall_fabric")(_furniture(30, 160, 0.2))  # chairs
register("hall_metal")(_furniture(100, 220, 0.05))  # trash cans, pillars' guards


@register("hall_ceiling")
def _ceiling(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Suspended ceiling tiles with a grid and light panels."""
    image = to_rgb(_grain(rng, size_px, (225, 225, 220), 0.04))
    n = int(rng.integers(3, 6))
    for k in range(n + 1):
        v = int(k * (size_px - 1) / n)
        cv2.line(image, (v, 0), (v, size_px), (170, 170, 165), 2)
        cv2.line(image, (0, v), (size_px, v), (170, 170, 165), 2)
    for _ in range(int(rng.integers(1, 3))):
        i, j = (int(v) for v in rng.integers(0, n, 2))
        cell = size_px // n
        cv2.rectangle(image, (j * cell + 4, i * cell + 4), ((j + 1) * cell - 4, (i + 1) * cell - 4), (255, 255, 245), -1)
    return image


@register("hall_pillar")
def _pillar(rng: np.random.Generator, size_px: int) -> np.ndarray:
    """Concrete pillar with a corner guard band low down and a sign at eye level."""
    image = to_rgb(_grain(rng, size_px, random_colour(rng, 120, 200), 0.1))
    guard = int(size_px * 0.82)
    cv2.rectangle(image, (0, guard), (size_px, size_px), random_colour(rng, 20, 100), -1)
    for k in range(0, size_px, size_px // 8):  # hazard stripes on the guard
        cv2.line(image, (k, size_px), (k + size_px // 10, guard), (230, 200, 40), 3)
    y = int(size_px * 0.35)
    cv2.rectangle(image, (size_px // 5, y), (4 * size_px // 5, y + size_px // 8), random_colour(rng), -1)
    scribble_text(image[y: y + size_px // 8], rng, 1, scale=size_px / 400)
    return image
