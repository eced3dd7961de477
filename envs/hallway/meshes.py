"""Build hallway prims in pybullet with whole-image textures on every box face.

pybullet's built-in box visual maps a texture atlas (one small, mirrored cell of the image per face), so a
textured wall would show ~1/16 of its texture. Textured boxes here get a GEOM_MESH visual instead
(:func:`envs.scene.boxmesh.box_mesh`, one tile per face): six faces, each with UVs over the full [0, 1]
square, upright when seen from outside. Collision shapes stay
pybullet primitives (GEOM_BOX/GEOM_CYLINDER), so lidar rays hit exactly what the camera sees.
Untextured prims go through :func:`envs.scene.builder.build` unchanged.
"""

from __future__ import annotations

import pybullet

from envs.scene import boxmesh, builder, textures


def build_scene(client_id: int, prims: list[builder.Prim] | tuple[builder.Prim, ...]) -> list[int]:
    """Create every prim as a static body; returns body ids in the order of ``prims``."""
    texture_ids: dict[textures.TextureSpec, int] = {}
    bodies: list[int] = []
    for prim in prims:
        if prim.kind != "box" or prim.texture is None:
            bodies.extend(builder.build(client_id, [prim]))
            continue
        vertices, normals, uvs, indices = boxmesh.box_mesh(prim.size_m)  # one tile per face, bottom included
        visual = pybullet.createVisualShape(pybullet.GEOM_MESH, vertices=vertices.tolist(), indices=indices.tolist(),
                                            uvs=uvs.tolist(), normals=normals.tolist(), physicsClientId=client_id)
        collision = -1
        if prim.solid:
            collision = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=prim.size_m,
                                                      physicsClientId=client_id)
        bodies.append(builder.static_body(client_id, prim, visual, collision, texture_ids))
    return bodies
