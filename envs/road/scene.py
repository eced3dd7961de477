"""The pybullet scene of one track, as a list of primitives built from its :class:`TrackSpec`.

Street furniture sits at heights both rigs see (parked cars, fences and signs at 0.5-2.5 m, house fronts and
tree crowns up to about 7 m) so a low car camera and a high truck camera share keypoints. Every textured
surface has its own seeded texture, so nothing repeats along the street. About 110-180 bodies per track;
what the render costs (shadows, bodies, texture sizes, tiles) is measured by ``python -m benchmarks.speed
render``: an 84 px frame at about 300 fps on an idle core, without shadows.
"""

from __future__ import annotations

import math

from envs.road.tracks import TrackSpec
from envs.scene.builder import Prim
from envs.scene.camera import Lighting
from envs.scene.textures import TextureSpec

ROAD_SEGMENT_M = 8.0
"""Length of one road-surface segment (each has its own asphalt texture) [m]."""
CURB_HEIGHT_M = 0.15
TILE_EDGE_M = 12.0
"""Box faces are cut into tiles no longer than this [m] (``envs.scene.boxmesh``): the same picture, and
1.11 / 1.28 / 1.26x faster at 64 / 84 / 128 px than whole faces (long lawns, curbs and lane lines waste
TinyRenderer's bounding-box raster); 8-16 m measure alike, 2-4 m tiles cost more vertex work than they save."""


def _tex(spec: TrackSpec, kind: str, counter: list[int], size_px: int = 256) -> TextureSpec:
    counter[0] += 1
    return TextureSpec(kind, spec.seed * 1000 + counter[0], size_px)


def _spans(spec: TrackSpec, x0: float, x1: float, margin_m: float = 0.0) -> list[tuple[float, float]]:
    """Pieces of [x0, x1] outside the cross streets (so curbs, sidewalks, fences leave the crossings open)."""
    cuts = sorted((c - spec.intersection_width_m / 2 - margin_m, c + spec.intersection_width_m / 2 + margin_m)
                  for c in spec.intersections_x_m)
    spans, start = [], x0
    for a, b in cuts:
        if a > start:
            spans.append((start, min(a, x1)))
        start = max(start, b)
    if start < x1:
        spans.append((start, x1))
    return [(a, b) for a, b in spans if b - a > 0.5]


def _split(a: float, b: float, max_len_m: float) -> list[tuple[float, float]]:
    n = max(1, math.ceil((b - a) / max_len_m))
    step = (b - a) / n
    return [(a + i * step, a + (i + 1) * step) for i in range(n)]


def lighting(spec: TrackSpec) -> Lighting:
    """The track's sun, without shadows: TinyRenderer's shadow pass made the render 2.7-2.9x slower, and
    its shadow map looks from the sun at the world origin through the camera's frustum, so on a 100 m
    street it casts no shadow of the houses or cars, only a dimming (diffuse x0.8) of 62% of the pixels,
    mean change 1.6% of the range (``python -m benchmarks.speed render``)."""
    return Lighting(direction=spec.sun_direction, ambient=spec.ambient, diffuse=spec.diffuse, specular=0.05,
                    shadows=False)


def build_prims(spec: TrackSpec) -> list[Prim]:
    """All static primitives of the track (road surface first: tests find it by ``tag == "road"``)."""
    rng = spec.rng("scene")
    count = [0]
    prims: list[Prim] = []
    hw = spec.road_half_width_m
    x_lo, x_hi = -12.0, spec.length_m + 12.0

    # road surface: short segments, each with its own asphalt, plus the cross streets
    for a, b in _split(x_lo, x_hi, ROAD_SEGMENT_M):
        prims.append(Prim("box", ((a + b) / 2, 0.0, -0.04), ((b - a) / 2, hw, 0.05), texture=_tex(spec, "asphalt", count),
                          tag="road", solid=False))
    for c in spec.intersections_x_m:
        for side in (-1, 1):
            centre_y = side * (hw + 30.0) / 2 + side * hw / 2
            prims.append(Prim("box", (c, centre_y, -0.04), (spec.intersection_width_m / 2, (30.0 - hw) / 2, 0.05),
                              texture=_tex(spec, "asphalt", count), tag="road", solid=False))

    # lawns either side (tiles so the grass texture is not stretched across the whole world)
    for a, b in _split(x_lo - 20, x_hi + 20, 60.0):
        for side in (-1, 1):
            prims.append(Prim("box", ((a + b) / 2, side * (hw + 22.0), -0.06), ((b - a) / 2, 22.0, 0.05),
                              texture=_tex(spec, "grass", count, 128), tag="ground", solid=False))

    # lane markings: dashed centre line, solid edge lines between driving and parking lanes
    centre_rgba = (0.95, 0.8, 0.2, 1.0) if rng.random() < 0.5 else (0.95, 0.95, 0.92, 1.0)
    dash = float(rng.uniform(2.5, 3.5))
    gap = float(rng.uniform(4.0, 6.0))
    x = x_lo + float(rng.uniform(0, gap))
    while x + dash < x_hi:
        if not spec.in_intersection(x + dash / 2, margin_m=dash / 2):
            prims.append(Prim("box", (x + dash / 2, 0.0, 0.012), (dash / 2, 0.07, 0.002), rgba=centre_rgba,
                              tag="marking", solid=False))
        x += dash + gap
    for a, b in _spans(spec, x_lo, x_hi):
        for side in (-1, 1):
            prims.append(Prim("box", ((a + b) / 2, side * spec.lane_width_m, 0.012), ((b - a) / 2, 0.06, 0.002),
                              rgba=(0.93, 0.93, 0.93, 1.0), tag="marking", solid=False))

    # curbs and sidewalks (open at the crossings)
    curb_rgba = (0.62, 0.62, 0.6, 1.0)
    sw = spec.sidewalk_width_m
    for a, b in _spans(spec, x_lo, x_hi):
        for side in (-1, 1):
            prims.append(Prim("box", ((a + b) / 2, side * (hw + 0.1), CURB_HEIGHT_M / 2), ((b - a) / 2, 0.1, CURB_HEIGHT_M / 2),
                              rgba=curb_rgba, tag="curb"))
            for a2, b2 in _split(a, b, 25.0):
                prims.append(Prim("box", ((a2 + b2) / 2, side * (hw + 0.2 + sw / 2), CURB_HEIGHT_M / 2 - 0.01),
                                  ((b2 - a2) / 2, sw / 2, CURB_HEIGHT_M / 2), texture=_tex(spec, "pavers", count),
                                  tag="sidewalk", solid=False))

    # parked cars: painted body plus a cabin with windows (their own texture each)
    for car in spec.parked_cars:
        y = car.side * (spec.lane_width_m + spec.parking_width_m / 2)
        prims.append(Prim("box", (car.x_m, y, 0.62), (car.length_m / 2, car.width_m / 2, 0.38), rgba=car.rgba,
                          tag="parked_car"))
        cabin_len = car.length_m * float(rng.uniform(0.45, 0.6))
        prims.append(Prim("box", (car.x_m + float(rng.uniform(-0.3, 0.3)), y, 1.24), (cabin_len / 2, car.width_m / 2 - 0.08, 0.26),
                          texture=_tex(spec, "car_glass", count, 128), tag="parked_car"))
    for x, y in spec.obstacles_xy_m:
        prims.append(Prim("cylinder", (x, y, 0.5), (0.35, 0.35, 0.5), rgba=(0.15, 0.35, 0.2, 1.0), tag="obstacle"))

    # houses, fences, trees, signs along both sides (never inside a crossing)
    setback_base = hw + 0.2 + sw
    for side in (-1, 1):
        x = x_lo + float(rng.uniform(0, 6))
        while x < x_hi:
            width = float(rng.uniform(7.0, 12.0))
            centre = x + width / 2
            if not spec.in_intersection(centre, margin_m=width / 2 + 1.0):
                setback = setback_base + float(rng.uniform(1.0, 4.5))
                depth, height = float(rng.uniform(6.0, 9.0)), float(rng.uniform(4.0, 8.0))
                prims.append(Prim("box", (centre, side * (setback + depth / 2), height / 2), (width / 2, depth / 2, height / 2),
                                  texture=_tex(spec, "facade", count), tag="house"))
                if rng.random() < 0.5:  # front fence at the sidewalk's back edge
                    fence_h = float(rng.uniform(0.8, 1.6))
                    prims.append(Prim("box", (centre, side * (setback_base + 0.6), fence_h / 2), (width / 2 - 0.3, 0.05, fence_h / 2),
                                      texture=_tex(spec, "fence", count, 128), tag="fence"))
                if rng.random() < 0.55:  # a tree in the front yard or on the sidewalk edge
                    tx = centre + float(rng.uniform(-width / 2, width / 2))
                    ty = side * (setback_base + float(rng.uniform(-sw + 0.6, 2.0)))
                    trunk_h = float(rng.uniform(1.8, 3.0))
                    prims.append(Prim("cylinder", (tx, ty, trunk_h / 2), (0.18, 0.18, trunk_h / 2),
                                      texture=_tex(spec, "bark", count, 64), tag="tree"))
                    crown = float(rng.uniform(1.3, 2.4))
                    prims.append(Prim("sphere", (tx, ty, trunk_h + crown * 0.8), (crown, crown, crown),
                                      texture=_tex(spec, "foliage", count, 128), tag="tree", solid=False))
                if rng.random() < 0.25:  # a sign board or poster on a post at 1.2-2.6 m
                    sx = centre + float(rng.uniform(-width / 2, width / 2))
                    sy = side * (setback_base - 0.4)
                    prims.append(Prim("box", (sx, sy, 0.9), (0.04, 0.04, 0.9), rgba=(0.3, 0.3, 0.32, 1.0), tag="sign"))
                    # turned towards oncoming traffic so both rigs see its face, not its edge
                    prims.append(Prim("box", (sx, sy, 1.9), (0.55, 0.04, 0.5), yaw_rad=side * float(rng.uniform(0.5, 1.1)),
                                      texture=_tex(spec, "poster", count, 128), tag="sign"))
            x += width + float(rng.uniform(1.5, 6.0))

    # street furniture at the curb, where both rigs see it: lamp posts with banners, bus-stop posters,
    # bins; each with its own seeded texture and spacing, so no two stretches of a street look alike
    furniture = spec.rng("furniture")  # its own stream: the houses above keep their layout
    for side in (-1, 1):
        x = x_lo + float(furniture.uniform(0, 8))
        while x < x_hi:
            if not spec.in_intersection(x, margin_m=1.5):
                y = side * (hw + 0.55)
                face_traffic = side * float(furniture.uniform(0.4, 1.1))
                pick = furniture.random()
                if pick < 0.4:  # lamp post with a banner at 2.4-3.4 m
                    pole_h = float(furniture.uniform(4.0, 5.5))
                    prims.append(Prim("cylinder", (x, y, pole_h / 2), (0.07, 0.07, pole_h / 2),
                                      rgba=(0.25, 0.26, 0.28, 1.0), tag="furniture", solid=False))
                    prims.append(Prim("box", (x, y, float(furniture.uniform(2.4, 3.4))), (0.35, 0.03, 0.5),
                                      yaw_rad=face_traffic, texture=_tex(spec, "poster", count, 128),
                                      tag="furniture", solid=False))
                elif pick < 0.75:  # a poster board on legs at 0.4-2.2 m
                    prims.append(Prim("box", (x, y, 1.3), (0.6, 0.04, 0.9), yaw_rad=face_traffic,
                                      texture=_tex(spec, "poster", count, 128), tag="furniture", solid=False))
                else:  # a bin
                    prims.append(Prim("box", (x, y, 0.45), (0.3, 0.3, 0.45), yaw_rad=face_traffic,
                                      texture=_tex(spec, "solid_noise", count, 64), tag="furniture", solid=False))
            x += float(furniture.uniform(5.0, 12.0))
    return prims
