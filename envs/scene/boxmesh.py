"""Boxes as tiled meshes: every face shows its whole texture, split into tiles no longer than a limit.

pybullet's own box maps one small cell of a texture atlas per face, so textured boxes are meshes (as in
the hallway's, which use one tile per face: six faces, UVs over the full image, upright seen from outside). Each face can
also be cut into a grid of tiles whose edges are at most ``max_edge_m`` long, the UVs interpolated across
the grid. TinyRenderer tests every pixel of a triangle's screen bounding box, and a long thin face (a
60 m lawn, a 40 m curb or lane line) seen in perspective has a bounding box of half the frame around a
sliver of pixels; shorter tiles cut that waste, while each extra triangle costs its vertex work
(about 0.13 us), so the limit is a trade-off measured by ``python -m benchmarks.speed render``. The
picture stays the same: the tiles lie in the face's plane and TinyRenderer interpolates UVs
perspective-correctly, so a tile shows exactly its part of the image.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pybullet

from envs.scene import builder, textures

# (bottom-left, bottom-right, top-right, top-left) UVs of a face seen from outside. TinyRenderer samples
# u right-to-left and v bottom-to-top relative to the PNG rows; this order shows the image upright. The
# half-texel inset keeps edge lookups inside the image (at exactly 0/1 TinyRenderer drew a white seam).
_INSET = 0.004
FACE_UVS = np.array([(1.0 - _INSET, _INSET), (_INSET, _INSET), (_INSET, 1.0 - _INSET), (1.0 - _INSET, 1.0 - _INSET)])


def box_faces(hx: float, hy: float, hz: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The six faces of a box with half extents [m]: (corners float[4, 3], outward normal float[3]) each.

    Corners run clockwise seen from outside (the order ``FACE_UVS`` maps upright); the last face is the
    bottom one.
    """
    faces = [
        ([(hx, hy, -hz), (hx, -hy, -hz), (hx, -hy, hz), (hx, hy, hz)], (1.0, 0.0, 0.0)),
        ([(-hx, -hy, -hz), (-hx, hy, -hz), (-hx, hy, hz), (-hx, -hy, hz)], (-1.0, 0.0, 0.0)),
        ([(-hx, hy, -hz), (hx, hy, -hz), (hx, hy, hz), (-hx, hy, hz)], (0.0, 1.0, 0.0)),
        ([(hx, -hy, -hz), (-hx, -hy, -hz), (-hx, -hy, hz), (hx, -hy, hz)], (0.0, -1.0, 0.0)),
        ([(-hx, hy, hz), (hx, hy, hz), (hx, -hy, hz), (-hx, -hy, hz)], (0.0, 0.0, 1.0)),
        ([(-hx, -hy, -hz), (hx, -hy, -hz), (hx, hy, -hz), (-hx, hy, -hz)], (0.0, 0.0, -1.0)),
    ]
    return [(np.array(corners, np.float64), np.array(normal, np.float64)) for corners, normal in faces]


def box_mesh(half_extents_m, max_edge_m: float = math.inf, bottom: bool = True
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(vertices float[V, 3], normals float[V, 3], uvs float[V, 2], indices int[T * 3]) of a box.

    Each face becomes an ns x nt grid of quads (ns, nt = its edge lengths / ``max_edge_m``, rounded up),
    two triangles per quad, counter-clockwise seen from outside (the side TinyRenderer draws).
    ``bottom=False`` leaves out the bottom face (never seen when the box stands on the ground).
    """
    if not max_edge_m > 0:
        raise ValueError(f"max_edge_m={max_edge_m}: use a positive tile edge length in metres (math.inf: no tiling)")
    vertices, normals, uvs, indices = [], [], [], []
    count = 0
    faces = box_faces(*(float(h) for h in half_extents_m))
    for corners, normal in faces if bottom else faces[:-1]:
        along, up = corners[1] - corners[0], corners[3] - corners[0]
        ns = max(1, math.ceil(np.linalg.norm(along) / max_edge_m - 1e-9))
        nt = max(1, math.ceil(np.linalg.norm(up) / max_edge_m - 1e-9))
        s, t = np.meshgrid(np.linspace(0.0, 1.0, ns + 1), np.linspace(0.0, 1.0, nt + 1))  # [nt + 1, ns + 1]
        s, t = s.reshape(-1, 1), t.reshape(-1, 1)
        vertices.append(corners[0] + s * along + t * up)
        normals.append(np.repeat(normal[None, :], len(s), axis=0))
        uvs.append(FACE_UVS[0] + s * (FACE_UVS[1] - FACE_UVS[0]) + t * (FACE_UVS[3] - FACE_UVS[0]))
        j, i = np.meshgrid(np.arange(nt), np.arange(ns), indexing="ij")
        v0 = (count + j * (ns + 1) + i).reshape(-1)
        v1, v3 = v0 + 1, v0 + ns + 1
        v2 = v3 + 1
        indices.append(np.stack([v0, v2, v1, v0, v3, v2], axis=1).reshape(-1))
        count += len(s)
    return (np.concatenate(vertices), np.concatenate(normals), np.concatenate(uvs),
            np.concatenate(indices).astype(np.int64))


def build_scene(client_id: int, prims, max_edge_m: float = math.inf,
                texture_path: Callable[[textures.TextureSpec], Path] = textures.texture_file) -> list[int]:
    """Create every prim as a static body (one per prim); returns body ids in the order of ``prims``.

    Boxes become tiled meshes (textured or flat colour) with a GEOM_BOX collision shape, so lidar rays
    and collision checks see exactly the box; a box whose bottom is at or below the ground leaves its
    bottom face out (no camera is below the ground). Cylinders and spheres go through
    :func:`envs.scene.builder.build` unchanged. ``texture_path`` maps a texture to its PNG (the speed
    benchmark passes resampled copies).
    """
    texture_ids: dict[textures.TextureSpec, int] = {}
    bodies: list[int] = []
    for prim in prims:
        if prim.kind != "box":
            bodies.extend(builder.build(client_id, [prim], texture_path))
            continue
        on_ground = prim.position_m[2] - prim.size_m[2] <= 0.0
        vertices, normals, uvs, indices = box_mesh(prim.size_m, max_edge_m, bottom=not on_ground)
        visual = pybullet.createVisualShape(
            pybullet.GEOM_MESH, vertices=vertices.tolist(), indices=indices.tolist(), uvs=uvs.tolist(),
            normals=normals.tolist(), rgbaColor=prim.rgba if prim.texture is None else (1, 1, 1, 1),
            physicsClientId=client_id)
        collision = -1
        if prim.solid:
            collision = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=prim.size_m,
                                                      physicsClientId=client_id)
        bodies.append(builder.static_body(client_id, prim, visual, collision, texture_ids, texture_path))
    return bodies
