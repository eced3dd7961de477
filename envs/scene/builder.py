"""Build a pybullet scene from a plain list of primitives.

Worlds (road tracks, hallway floors) describe themselves as data: a list of :class:`Prim` plus a
:class:`~envs.scene.camera.Lighting`. This module turns that list into bodies in one pybullet client.
The same list is what collision geometry and tests read, so the picture and the physics cannot disagree.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import pybullet

from envs.scene import textures


@dataclasses.dataclass(frozen=True)
class Prim:
    """One static body of a scene.

    ``size_m`` is (half-length x, half-width y, half-height z) for a box, (radius, radius, half-height)
    for a cylinder and (radius, radius, radius) for a sphere. ``position_m`` is the centre.
    """

    kind: str
    position_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    texture: textures.TextureSpec | None = None
    tag: str = ""
    """What it is (``parked_car``, ``wall``, ``bench``...): read by collision checks and tests."""
    solid: bool = True
    """Part of the collision geometry (road surface and decals are not)."""
    movable: bool = False
    """May be moved between floor variants (hallway perturbation)."""

    def footprint(self) -> tuple[float, float, float, float, float]:
        """(x, y, half_length, half_width, yaw) of the body's ground footprint [m, rad]."""
        x, y, _ = self.position_m
        if self.kind == "box":
            return x, y, self.size_m[0], self.size_m[1], self.yaw_rad
        return x, y, self.size_m[0], self.size_m[0], 0.0


def _visual_and_collision(client_id: int, prim: Prim) -> tuple[int, int]:
    if prim.kind == "box":
        vis = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=prim.size_m, rgbaColor=prim.rgba,
                                         physicsClientId=client_id)
        col = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=prim.size_m, physicsClientId=client_id)
    elif prim.kind == "cylinder":
        vis = pybullet.createVisualShape(pybullet.GEOM_CYLINDER, radius=prim.size_m[0], length=2 * prim.size_m[2],
                                         rgbaColor=prim.rgba, physicsClientId=client_id)
        col = pybullet.createCollisionShape(pybullet.GEOM_CYLINDER, radius=prim.size_m[0], height=2 * prim.size_m[2],
                                            physicsClientId=client_id)
    elif prim.kind == "sphere":
        vis = pybullet.createVisualShape(pybullet.GEOM_SPHERE, radius=prim.size_m[0], rgbaColor=prim.rgba,
                                         physicsClientId=client_id)
        col = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=prim.size_m[0], physicsClientId=client_id)
    else:
        raise ValueError(f"unknown primitive kind {prim.kind!r}; use box, cylinder or sphere")
    return vis, col


def build(client_id: int, prims: list[Prim], texture_path: Callable[[textures.TextureSpec], Path] = textures.texture_file
          ) -> list[int]:
    """Create every primitive as a static body in ``client_id``; returns body ids in the same order.

    ``texture_path`` maps a texture to its PNG (default: render it into the texture cache)."""
    texture_ids: dict[textures.TextureSpec, int] = {}
    bodies = []
    for prim in prims:
        vis, col = _visual_and_collision(client_id, prim)
        bodies.append(static_body(client_id, prim, vis, col if prim.solid else -1, texture_ids, texture_path))
    return bodies


def static_body(client_id: int, prim: Prim, visual: int, collision: int,
                texture_ids: dict[textures.TextureSpec, int],
                texture_path: Callable[[textures.TextureSpec], Path] = textures.texture_file) -> int:
    """A mass-0 body at ``prim``'s pose from ready shapes (``collision`` -1: none), textured when ``prim`` is.

    ``texture_ids`` caches loaded textures per client across calls (one ``loadTexture`` per texture)."""
    body = pybullet.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=prim.position_m,
        baseOrientation=pybullet.getQuaternionFromEuler((0.0, 0.0, prim.yaw_rad)),
        physicsClientId=client_id,
    )
    if prim.texture is not None:
        if prim.texture not in texture_ids:
            texture_ids[prim.texture] = pybullet.loadTexture(str(texture_path(prim.texture)), physicsClientId=client_id)
        pybullet.changeVisualShape(body, -1, textureUniqueId=texture_ids[prim.texture], rgbaColor=(1, 1, 1, 1),
                                   physicsClientId=client_id)
    return body


def new_client() -> int:
    """A fresh headless pybullet client (DIRECT: no window, no GPU)."""
    return pybullet.connect(pybullet.DIRECT)


def close_client(client_id: int) -> None:
    try:
        pybullet.disconnect(physicsClientId=client_id)
    except pybullet.error:  # already closed
        pass
