"""Build hallway prims in pybullet with whole-image textures on every box face.

pybullet's built-in box visual maps a texture atlas (one small, mirrored cell of the image per face), so a
textured wall would show ~1/16 of its texture. Textured boxes here get a GEOM_MESH visual instead: six
faces, each with UVs over the full [0, 1] square, upright when seen from outside. Collision shapes stay
pybullet primitives (GEOM_BOX/GEOM_CYLINDER), so lidar rays hit exactly what the camera sees.
Untextured prims go through :func:`envs.scene.builder.build` unchanged.
"""

from __future__ import annotations

import pybullet

from envs.scene import builder, textures

# (bottom-left, bottom-right, top-right, top-left) UVs of a face seen from outside. TinyRenderer samples
# u right-to-left and v bottom-to-top relative to the PNG rows; this order shows the image upright. The
# half-texel inset keeps edge lookups inside the image (at exactly 0/1 TinyRenderer drew a white seam).
_INSET = 0.004
_FACE_UVS = ((1.0 - _INSET, _INSET), (_INSET, _INSET), (_INSET, 1.0 - _INSET), (1.0 - _INSET, 1.0 - _INSET))


def box_mesh(hx: float, hy: float, hz: float) -> tuple[list, list, list, list]:
    """(vertices, normals, uvs, indices) of a box with half extents [m]: 24 vertices, 12 triangles."""
    vertices: list[tuple[float, float, float]] = []
    normals: list[tuple[float, float, float]] = []
    uvs: list[tuple[float, float]] = []
    indices: list[int] = []

    def face(corners, normal):
        # corners in the mirrored order (clockwise seen from outside), hence the swapped triangle order
        base = len(vertices)
        vertices.extend(corners)
        normals.extend([normal] * 4)
        uvs.extend(_FACE_UVS)
        # counter-clockwise seen from outside (the side TinyRenderer draws)
        indices.extend([base, base + 2, base + 1, base, base + 3, base + 2])

    face([(hx, hy, -hz), (hx, -hy, -hz), (hx, -hy, hz), (hx, hy, hz)], (1.0, 0.0, 0.0))
    face([(-hx, -hy, -hz), (-hx, hy, -hz), (-hx, hy, hz), (-hx, -hy, hz)], (-1.0, 0.0, 0.0))
    face([(-hx, hy, -hz), (hx, hy, -hz), (hx, hy, hz), (-hx, hy, hz)], (0.0, 1.0, 0.0))
    face([(hx, -hy, -hz), (-hx, -hy, -hz), (-hx, -hy, hz), (hx, -hy, hz)], (0.0, -1.0, 0.0))
    face([(-hx, hy, hz), (hx, hy, hz), (hx, -hy, hz), (-hx, -hy, hz)], (0.0, 0.0, 1.0))
    face([(-hx, -hy, -hz), (hx, -hy, -hz), (hx, hy, -hz), (-hx, hy, -hz)], (0.0, 0.0, -1.0))
    return vertices, normals, uvs, indices


def build_scene(client_id: int, prims: list[builder.Prim] | tuple[builder.Prim, ...]) -> list[int]:
    """Create every prim as a static body; returns body ids in the order of ``prims``."""
    texture_ids: dict[textures.TextureSpec, int] = {}
    bodies: list[int] = []
    for prim in prims:
        if prim.kind != "box" or prim.texture is None:
            bodies.extend(builder.build(client_id, [prim]))
            continue
        vertices, normals, uvs, indices = box_mesh(*prim.size_m)
        visual = pybullet.createVisualShape(pybullet.GEOM_MESH, vertices=vertices, indices=indices, uvs=uvs,
                                            normals=normals, physicsClientId=client_id)
        collision = -1
        if prim.solid:
            collision = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=prim.size_m,
                                                      physicsClientId=client_id)
        bodies.append(builder.static_body(client_id, prim, visual, collision, texture_ids))
    return bodies
