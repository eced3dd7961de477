"""Hallway floor specs as data: lists of :class:`~envs.scene.builder.Prim` plus a Lighting.

Paper, section V-B (Karnan et al., ICRA 2022): a Jackal patrols an office floor clockwise, taking the
first right at intersections and driving straight in the hallways; it is then deployed on the same floor
with movable objects (trash cans, doors, whiteboards, chairs, benches) moved, and on another floor with a
different plan and dim light.

A floor is a closed, clockwise, rectilinear loop of corridors (centre line ``route_vertices``) with
dead-end side corridors (stubs) that open to the left of travel (outward, so they are never "the first
right") or straight on at corners (so corners are T-junctions whose first right is the loop). Walls,
carpet and ceiling are built from the loop; doors, posters, boards and windows decorate the walls;
furniture stands against the walls, leaving a free lane of at least ``half_width - max_depth`` around the
centre line. Everything random comes from the plan's seed; the perturbed variant re-draws only the
movable prims from a second seed, so texture and structure streams stay identical.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from envs.hallway import textures as _hallway_textures  # noqa: F401  (registers the generators)
from envs.hallway.route import LoopRoute
from envs.scene.builder import Prim
from envs.scene.camera import Lighting
from envs.scene.textures import TextureSpec

WALL_THICKNESS_M = 0.1
CORNER_CLEARANCE_M = 1.8
"""Furniture keeps this far (along the corridor) from loop corners, where the expert cuts the corner."""
MOVABLE_TAGS = ("door", "trash_can", "chair", "bench", "whiteboard")


@dataclasses.dataclass(frozen=True)
class Stub:
    """A dead-end side corridor off the outer wall of route edge ``edge`` centred ``t_m`` from its start."""

    edge: int
    t_m: float
    depth_m: float = 2.5


@dataclasses.dataclass(frozen=True)
class FloorPlan:
    """Everything that defines a floor; :func:`build_floor` turns it into prims."""

    name: str
    route_vertices: tuple[tuple[float, float], ...]
    """Corridor centre-line corners [m], clockwise; the robot starts on edge 0 (vertex 0 -> vertex 1)."""
    start_s_m: float
    """Start position along edge 0 [m]."""
    stubs: tuple[Stub, ...]
    lighting: Lighting
    seed: int
    """Seeds structure, decoration and textures."""
    half_width_m: float = 1.1
    """Half the corridor width [m] (wall face to centre line)."""
    wall_height_m: float = 2.6
    wall_kind: str = "hall_wall"
    carpet_kind: str = "hall_carpet"
    n_obstacles: int = 12
    door_every_m: float = 7.0
    """Mean spacing of doors along the walls [m]."""


@dataclasses.dataclass(frozen=True, eq=False)
class FloorSpec:
    """A built floor: prims (static bodies), light, the patrol loop and the nominal start pose."""

    name: str
    prims: tuple[Prim, ...]
    lighting: Lighting
    route: LoopRoute
    start_pose: tuple[float, float, float]
    """(x [m], y [m], yaw [rad]) of the nominal start."""
    half_width_m: float
    wall_height_m: float


# --------------------------------------------------------------------------------------------------
# The three floors of the benchmark
# --------------------------------------------------------------------------------------------------
TRAIN_LIGHT = Lighting(direction=(0.2, 0.3, 1.0), ambient=0.75, diffuse=0.35, specular=0.02, shadows=False)
DIM_LIGHT = Lighting(direction=(-0.3, 0.2, 1.0), ambient=0.38, diffuse=0.18, specular=0.01, shadows=False)

# 16 m x 9 m loop (50 m a lap: ~170-200 steps at 1.2 m/s and 0.25 s), start on the west corridor heading
# north. Stubs: two corners continue straight on, three side corridors branch outward.
TRAIN_PLAN = FloorPlan(
    name="train",
    route_vertices=((0.0, 0.0), (0.0, 9.0), (16.0, 9.0), (16.0, 0.0)),
    start_s_m=2.0,
    stubs=(Stub(edge=1, t_m=0.0), Stub(edge=3, t_m=0.0), Stub(edge=1, t_m=8.0), Stub(edge=2, t_m=4.5),
           Stub(edge=3, t_m=10.0)),
    lighting=TRAIN_LIGHT,
    seed=301,
)

# A different plan: an L-shaped loop (one left turn at the reflex corner), other dimensions, cooler
# walls, darker carpet and dim light.
OTHER_PLAN = FloorPlan(
    name="other",
    route_vertices=((0.0, 0.0), (0.0, 10.0), (8.0, 10.0), (8.0, 5.0), (14.0, 5.0), (14.0, 0.0)),
    start_s_m=2.0,
    stubs=(Stub(edge=1, t_m=4.0), Stub(edge=2, t_m=0.0), Stub(edge=4, t_m=2.5), Stub(edge=5, t_m=7.0)),
    lighting=DIM_LIGHT,
    seed=777,
    wall_kind="hall_wall_alt",
    carpet_kind="hall_carpet_alt",
    n_obstacles=10,
)


# --------------------------------------------------------------------------------------------------
# Building
# --------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class _Edge:
    a: np.ndarray  # start vertex [2]
    u: np.ndarray  # unit direction [2]
    n: np.ndarray  # unit left normal [2] (outward for a clockwise loop)
    length_m: float
    yaw_rad: float


class _Seeds:
    """Texture seeds unique within a floor (no two textures alike)."""

    def __init__(self, base: int):
        self._next = base * 100_000

    def __call__(self, kind: str, size_px: int = 256) -> TextureSpec:
        self._next += 1
        return TextureSpec(kind, self._next, size_px)


def _edges(vertices: np.ndarray) -> list[_Edge]:
    out = []
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0), strict=True):
        d = b - a
        length = float(np.linalg.norm(d))
        u = d / length
        out.append(_Edge(a=a, u=u, n=np.array([-u[1], u[0]]), length_m=length, yaw_rad=math.atan2(u[1], u[0])))
    return out


def _at(edge: _Edge, s_m: float, normal_m: float) -> tuple[float, float]:
    p = edge.a + edge.u * s_m + edge.n * normal_m
    return float(p[0]), float(p[1])


def _subtract(interval: tuple[float, float], holes: list[tuple[float, float]]) -> list[tuple[float, float]]:
    pieces = [interval]
    for h0, h1 in holes:
        nxt = []
        for p0, p1 in pieces:
            if h1 <= p0 or h0 >= p1:
                nxt.append((p0, p1))
                continue
            if h0 > p0:
                nxt.append((p0, h0))
            if h1 < p1:
                nxt.append((h1, p1))
        pieces = nxt
    return [(p0, p1) for p0, p1 in pieces if p1 - p0 > 0.05]


def _split(p0: float, p1: float, max_len_m: float) -> list[tuple[float, float]]:
    n = max(1, math.ceil((p1 - p0) / max_len_m))
    cuts = np.linspace(p0, p1, n + 1)
    return list(zip(cuts[:-1], cuts[1:], strict=True))


def build_floor(plan: FloorPlan, perturb_seed: int | None = None) -> FloorSpec:
    """Build ``plan``; with ``perturb_seed`` the movable prims are re-placed (same prims, other poses)."""
    h = plan.half_width_m
    H = plan.wall_height_m
    th = WALL_THICKNESS_M
    rng = np.random.default_rng([plan.seed, 1])  # structure, decoration, textures
    seeds = _Seeds(plan.seed)
    vertices = np.asarray(plan.route_vertices, np.float64)
    LoopRoute(vertices)  # raises unless the centre line runs clockwise
    edges = _edges(vertices)
    k = len(edges)
    normals_sum = [edges[i - 1].n + edges[i].n for i in range(k)]  # miter offsets at each vertex
    prims: list[Prim] = []

    # carpet: one tile per ~4.5 m of straight corridor plus a square at every corner (the 0.24 m camera
    # sees mostly floor, so it gets many distinct tiles); ceiling: one panel per corridor, corner to
    # corner (fewer bodies: faster). Surfaces reach under the walls (no background seam at the skirting)
    # and overlapping ones sit a few mm apart so they do not flicker.
    for i, e in enumerate(edges):
        for s0, s1 in _split(h, e.length_m - h, 4.5):
            cx, cy = _at(e, 0.5 * (s0 + s1), 0.0)
            prims.append(Prim("box", (cx, cy, -0.01), (0.5 * (s1 - s0), h + th, 0.01), e.yaw_rad,
                              texture=seeds(plan.carpet_kind), tag="carpet", solid=False))
        vx, vy = (float(v) for v in vertices[i])
        prims.append(Prim("box", (vx, vy, -0.013), (h + th, h + th, 0.01), 0.0, texture=seeds(plan.carpet_kind),
                          tag="carpet", solid=False))
        cx, cy = _at(e, 0.5 * e.length_m, 0.0)
        prims.append(Prim("box", (cx, cy, H + 0.01 + 0.002 * (i % 2)), (0.5 * e.length_m + h, h + th, 0.01), e.yaw_rad,
                          texture=seeds("hall_ceiling"), tag="ceiling", solid=False))

    # walls: outer (left of travel, +h) with stub openings, inner (-h) closed
    walls: list[tuple[int, int, float, float]] = []  # (edge, side, s0, s1) of each wall piece facing the corridor

    def wall(e: _Edge, s0: float, s1: float, normal_m: float, kind: str, tag: str = "wall") -> None:
        cx, cy = _at(e, 0.5 * (s0 + s1), normal_m)
        prims.append(Prim("box", (cx, cy, H / 2), (0.5 * (s1 - s0), th / 2, H / 2), e.yaw_rad,
                          texture=seeds(kind), tag=tag))

    for i, e in enumerate(edges):
        nxt = (i + 1) % k
        for side in (+1, -1):
            start = float(np.dot(side * h * normals_sum[i], e.u))
            end = e.length_m + float(np.dot(side * h * normals_sum[nxt], e.u))
            # extend by the wall thickness so corners close
            interval = (start - th * (start < 0), end + th * (end > e.length_m))
            holes = [(st.t_m - h, st.t_m + h) for st in plan.stubs if st.edge == i and side > 0]
            for p0, p1 in _subtract(interval, holes):
                for s0, s1 in _split(p0, p1, 3.2):
                    wall(e, s0, s1, side * (h + th / 2), plan.wall_kind)
                    walls.append((i, side, max(s0, 0.0), min(s1, e.length_m)))

    for st in plan.stubs:  # side corridors: two side walls, an end wall (a window or board), floor, ceiling
        e = edges[st.edge]
        for s in (st.t_m - h - th / 2, st.t_m + h + th / 2):
            cx, cy = _at(e, s, h + st.depth_m / 2)
            prims.append(Prim("box", (cx, cy, H / 2), (st.depth_m / 2 + th / 2, th / 2, H / 2),
                              e.yaw_rad + math.pi / 2, texture=seeds(plan.wall_kind), tag="wall"))
        cx, cy = _at(e, st.t_m, h + st.depth_m + th / 2)
        prims.append(Prim("box", (cx, cy, H / 2), (h + th, th / 2, H / 2), e.yaw_rad,
                          texture=seeds("hall_window" if rng.random() < 0.5 else "notice_board"), tag="wall"))
        cx, cy = _at(e, st.t_m, h + st.depth_m / 2)
        for z, tag, kind in ((-0.013, "carpet", plan.carpet_kind), (H + 0.013, "ceiling", "hall_ceiling")):
            prims.append(Prim("box", (cx, cy, z), (h + th, st.depth_m / 2 + th, 0.01), e.yaw_rad, texture=seeds(kind),
                              tag=tag, solid=False))

    # wall decoration: doors (movable: closed or ajar), posters low and at eye level, boards, windows
    doors: list[tuple[int, int, float, float, TextureSpec, int]] = []  # edge, side, s0, s1, texture, hinge
    decor_intervals: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for i, side, s0, s1 in walls:
        e = edges[i]
        taken = decor_intervals.setdefault((i, side), [])
        usable = (s0 + 0.3, s1 - 0.3)
        if usable[1] - usable[0] < 1.0:
            continue
        items = []
        if rng.random() < (s1 - s0) / plan.door_every_m:
            items.append("door")
        items.append(str(rng.choice(["poster_low", "poster", "board", "window" if side > 0 else "poster_low"])))
        if rng.random() < 0.5:
            items.append("poster_low")
        for item in items:
            width = {"door": 0.9, "board": 1.2, "window": 1.4}.get(item, float(rng.uniform(0.35, 0.8)))
            if usable[1] - usable[0] < width:
                continue
            for _ in range(8):
                c = float(rng.uniform(usable[0] + width / 2, usable[1] - width / 2))
                span = (c - width / 2 - 0.1, c + width / 2 + 0.1)
                if all(span[1] <= a or span[0] >= b for a, b in taken):
                    break
            else:
                continue
            taken.append(span)
            if item == "door":
                doors.append((i, side, c - width / 2, c + width / 2, seeds("hall_door"), int(rng.integers(2))))
                continue
            if item == "poster_low":
                height = float(rng.uniform(0.3, 0.6))
                z0 = float(rng.uniform(0.12, 0.35))
                kind = "poster"
            elif item == "poster":
                height = float(rng.uniform(0.5, 0.9))
                z0 = float(rng.uniform(0.7, 1.1))
                kind = "poster"
            elif item == "board":
                height, z0, kind = 0.9, 0.8, "notice_board"
            else:
                height, z0, kind = 1.2, 0.9, "hall_window"
            cx, cy = _at(e, c, side * (h - 0.01))
            prims.append(Prim("box", (cx, cy, z0 + height / 2), (width / 2, 0.01, height / 2), e.yaw_rad,
                              texture=seeds(kind), tag=item.replace("_low", ""), solid=False))

    # furniture slots: along straight parts, away from corners, stub mouths and doors
    kinds = ["trash_can", "bench", "chair", "whiteboard", "pillar", "cabinet"]
    furniture = []
    # an even, shuffled mix of kinds (movable ones first in the cycle, so small floors still get them)
    cycle = [kinds[j % len(kinds)] for j in range(plan.n_obstacles)]
    for kind in rng.permutation(cycle):
        kind = str(kind)
        texture = seeds({"bench": "hall_wood", "chair": "hall_fabric", "trash_can": "hall_metal",
                         "whiteboard": "whiteboard", "pillar": "hall_pillar", "cabinet": "hall_metal"}[kind])
        furniture.append((kind, texture, float(rng.uniform(-0.1, 0.1))))
    base_layout = _place_furniture(plan, edges, furniture, doors, np.random.default_rng([plan.seed, 2]), None)
    layout = base_layout
    door_open = [bool(v) for v in np.random.default_rng([plan.seed, 3]).random(len(doors)) < 0.25]
    if perturb_seed is not None:
        prng = np.random.default_rng([plan.seed, 4, perturb_seed])
        layout = _place_furniture(plan, edges, furniture, doors, prng, base_layout)
        door_open = [not o if prng.random() < 0.6 else o for o in door_open]

    for (i, side, d0, d1, texture, hinge), is_open in zip(doors, door_open, strict=True):
        prims.append(_door(edges[i], side, d0, d1, texture, hinge, is_open, h))
    for (kind, texture, yaw_jitter), slot in zip(furniture, layout, strict=True):
        prims.append(_furniture_prim(edges, kind, texture, yaw_jitter, slot, h))

    start = _at(edges[0], plan.start_s_m, 0.0)
    route_vertices = np.vstack([np.array(start)[None], vertices[1:], vertices[:1]])
    return FloorSpec(name=plan.name if perturb_seed is None else f"{plan.name}-perturbed", prims=tuple(prims),
                     lighting=plan.lighting, route=LoopRoute(route_vertices),
                     start_pose=(start[0], start[1], edges[0].yaw_rad), half_width_m=h, wall_height_m=H)


# furniture: (half length along the wall, half depth, half height) [m]
_FURNITURE_SIZE_M = {
    "bench": (0.6, 0.2, 0.23), "chair": (0.22, 0.22, 0.45), "trash_can": (0.18, 0.18, 0.33),
    "whiteboard": (0.6, 0.05, 0.9), "pillar": (0.22, 0.22, 1.3), "cabinet": (0.45, 0.22, 0.55),
}
_WALL_GAP_M = {"whiteboard": 0.25}
"""Whiteboards stand a little off the wall on their feet."""


def _place_furniture(plan: FloorPlan, edges: list[_Edge], furniture, doors, rng: np.random.Generator,
                     base_layout: list[tuple[int, int, float]] | None) -> list[tuple[int, int, float]]:
    """(edge, side, s) for each item: seeded rejection sampling keeping 1 m gaps, stub mouths and doors free.

    With ``base_layout`` only movable items are re-drawn (pillars and cabinets keep their slot).
    """
    h = plan.half_width_m
    blocked: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for st in plan.stubs:
        blocked.setdefault((st.edge, +1), []).append((st.t_m - h - 0.5, st.t_m + h + 0.5))
    for i, side, d0, d1, *_ in doors:
        blocked.setdefault((i, side), []).append((d0 - 0.2, d1 + 0.2))
    lengths = np.array([e.length_m for e in edges])
    layout: list[tuple[int, int, float] | None] = [None] * len(furniture)
    order = list(range(len(furniture)))
    if base_layout is not None:  # fixed items first, so moved ones avoid them
        order.sort(key=lambda j: furniture[j][0] in MOVABLE_TAGS)
    for j in order:
        kind = furniture[j][0]
        half = _FURNITURE_SIZE_M[kind][0] + 0.1
        if base_layout is not None and kind not in MOVABLE_TAGS:
            layout[j] = base_layout[j]
            i, side, s = base_layout[j]
            blocked.setdefault((i, side), []).append((s - half - 0.35, s + half + 0.35))
            continue
        for _ in range(200):
            i = int(rng.choice(len(edges), p=lengths / lengths.sum()))
            side = int(rng.choice([-1, 1]))
            lo, hi = CORNER_CLEARANCE_M + half, edges[i].length_m - CORNER_CLEARANCE_M - half
            if hi <= lo:
                continue
            s = float(rng.uniform(lo, hi))
            if all(s + half + 0.35 <= a or s - half - 0.35 >= b for a, b in blocked.get((i, side), [])):
                break
        else:
            raise RuntimeError(f"floor {plan.name}: no free wall slot for a {kind}; lower n_obstacles")
        layout[j] = (i, side, s)
        blocked.setdefault((i, side), []).append((s - half - 0.35, s + half + 0.35))
    return [slot for slot in layout if slot is not None]


def _furniture_prim(edges, kind: str, texture: TextureSpec, yaw_jitter: float, slot, h: float) -> Prim:
    i, side, s = slot
    e = edges[i]
    hx, hy, hz = _FURNITURE_SIZE_M[kind]
    if kind in ("pillar", "whiteboard"):
        yaw_jitter = 0.0
    # footprint depth grows with the yaw jitter: keep the rotated box off the wall
    depth = abs(hx * math.sin(yaw_jitter)) + abs(hy * math.cos(yaw_jitter))
    cx, cy = _at(e, s, side * (h - depth - _WALL_GAP_M.get(kind, 0.02)))
    if kind == "trash_can":
        return Prim("cylinder", (cx, cy, hz), (hx, hx, hz), 0.0, texture=texture, tag=kind,
                    movable=True)
    return Prim("box", (cx, cy, hz), (hx, hy, hz), e.yaw_rad + yaw_jitter, texture=texture, tag=kind,
                movable=kind in MOVABLE_TAGS)


def _door(e: _Edge, side: int, s0: float, s1: float, texture: TextureSpec, hinge: int, is_open: bool,
          h: float) -> Prim:
    """Door leaf 2.05 m tall: flush with the wall when closed, swung 25 deg into the corridor when ajar."""
    width, half_t, height = s1 - s0, 0.02, 2.05
    if not is_open:
        cx, cy = _at(e, 0.5 * (s0 + s1), side * (h - half_t - 0.005))
        return Prim("box", (cx, cy, height / 2), (width / 2, half_t, height / 2), e.yaw_rad, texture=texture,
                    tag="door", movable=True)
    angle = math.radians(25.0)
    hinge_s = s0 if hinge == 0 else s1
    direction = 1.0 if hinge == 0 else -1.0  # the leaf swings from the hinge towards the door's centre
    mid_s = hinge_s + direction * 0.5 * width * math.cos(angle)
    mid_n = side * (h - half_t - 0.5 * width * math.sin(angle))
    cx, cy = _at(e, mid_s, mid_n)
    yaw = e.yaw_rad + direction * side * -angle
    return Prim("box", (cx, cy, height / 2), (width / 2, half_t, height / 2), yaw, texture=texture,
                tag="door", movable=True)


def training_floor() -> FloorSpec:
    """`voila/Hallway-v0`."""
    return build_floor(TRAIN_PLAN)


def perturbed_floor(perturb_seed: int = 1) -> FloorSpec:
    """`voila/Hallway-Perturbed-v0`: the training floor with movable objects moved."""
    return build_floor(TRAIN_PLAN, perturb_seed=perturb_seed)


def other_floor() -> FloorSpec:
    """`voila/Hallway-OtherFloor-v0`: another plan and look, dimly lit."""
    return build_floor(OTHER_PLAN)


FLOORS = {"train": training_floor, "perturbed": perturbed_floor, "other": other_floor}
