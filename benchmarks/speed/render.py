"""What a road frame costs to render: shadows, draw calls, texture sizes and face tiles, at 64, 84 and 128 px.

    python -m benchmarks.speed render [--world voila/Road-01-v0] [--frames 40] [--rounds 5]
                                      [--resolutions 64 84 128]

Every variant is the same street built into its own pybullet client and rendered (TinyRenderer) at the
same poses: ``--frames`` poses evenly spaced along one expert drive, seen from the imitator's rig. The
variants are timed interleaved, round after round, and each keeps its best round, in CPU time of this
process (the render is single-threaded C++, so on a shared machine CPU time measures the render and wall
time mostly the neighbours; both are printed). Rows, each with its reference:

    before                  one body per prim as main built them (envs.hallway.meshes), shadows on
    before, no shadows      (ref: before)        what shadows cost
    now                     (ref: before)        the env's own build and lighting
    now + shadows           (ref: now)           what shadows cost in the new build
    now, whole faces        (ref: now)           what the face tiles buy (envs.scene.boxmesh)
    textures x0.5 / x2      (ref: now)           the same images resampled: what texture size costs
    flat: a body per prim   (ref: -)             draw calls: textures dropped, one body per prim ...
    flat: a body per colour (ref: flat ...)      ... vs the same triangles merged into one body per colour

Columns: frames/s (CPU, wall), speed-up over its reference (CPU), and the picture against the
reference's frames at the same poses: mean absolute difference / 255 and the share of pixels changed.
The last lines: the road render now against before at each resolution, and the 200 frames/s target at 84 px.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import gymnasium
import numpy as np
import pybullet
from tqdm import tqdm

import envs  # noqa: F401  (registers the worlds)
from envs.road.scene import TILE_EDGE_M
from envs.scene import boxmesh, builder, camera, textures

TARGET_FPS_84 = 200.0


def expert_poses(world_id: str, n_frames: int, seed: int = 0) -> tuple[list[np.ndarray], gymnasium.Env]:
    """``n_frames`` poses (x_m, y_m, yaw_rad) evenly spaced along one expert episode, and the env."""
    env = gymnasium.make(world_id, resolution=16)
    base = env.unwrapped
    _, info = env.reset(seed=seed)
    poses = [info["pose"]]
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(base.expert_action())
        poses.append(info["pose"])
        done = terminated or truncated
    picks = np.linspace(0, len(poses) - 1, n_frames).round().astype(int)
    return [poses[i] for i in picks], env


def merged_by_colour(client_id: int, prims, max_edge_m: float) -> None:
    """Flat-colour boxes merged into one mesh body per colour (world-space vertices); other prims one body each."""
    groups: dict[tuple, list] = {}
    for prim in prims:
        if prim.kind == "box":
            groups.setdefault(tuple(prim.rgba), []).append(prim)
        else:
            builder.build(client_id, [prim])
    for rgba, members in groups.items():
        parts = []
        for prim in members:
            vertices, normals, uvs, indices = boxmesh.box_mesh(prim.size_m, max_edge_m,
                                                               bottom=prim.position_m[2] - prim.size_m[2] > 0.0)
            c, s = math.cos(prim.yaw_rad), math.sin(prim.yaw_rad)
            rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            parts.append((vertices @ rotation.T + np.asarray(prim.position_m), normals @ rotation.T, uvs, indices))
        offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
        visual = pybullet.createVisualShape(
            pybullet.GEOM_MESH, vertices=np.concatenate([p[0] for p in parts]).tolist(),
            normals=np.concatenate([p[1] for p in parts]).tolist(), uvs=np.concatenate([p[2] for p in parts]).tolist(),
            indices=np.concatenate([p[3] + o for p, o in zip(parts, offsets, strict=True)]).tolist(),
            rgbaColor=rgba, physicsClientId=client_id)
        pybullet.createMultiBody(baseMass=0.0, baseVisualShapeIndex=visual, physicsClientId=client_id)


def resampled_textures(folder: Path, scale: float) -> Callable[[textures.TextureSpec], Path]:
    """A ``texture_path`` giving each texture's own image resampled by ``scale`` (area down, nearest up)."""

    def path(spec: textures.TextureSpec) -> Path:
        source = textures.texture_file(spec)
        out = folder / f"x{scale:g}-{source.name}"
        if not out.exists():
            image = cv2.imread(str(source))
            side = max(4, round(image.shape[0] * scale))
            interpolation = cv2.INTER_AREA if scale < 1 else cv2.INTER_NEAREST
            cv2.imwrite(str(out), cv2.resize(image, (side, side), interpolation=interpolation))
        return out

    return path


def _client(build: Callable[[int], object]) -> int:
    client = builder.new_client()
    build(client)
    return client


def _frames(client: int, poses, rig, resolution: int, lighting) -> tuple[np.ndarray, float, float]:
    """(frames uint8 [N, R, R, 3], CPU seconds, wall seconds) of rendering ``poses``."""
    cpu, wall = time.process_time(), time.perf_counter()
    frames = [camera.render(client, camera.view_matrix(float(p[0]), float(p[1]), float(p[2]), rig), rig, resolution,
                            lighting) for p in poses]
    return np.stack(frames), time.process_time() - cpu, time.perf_counter() - wall


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed render", description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="voila/Road-01-v0")
    parser.add_argument("--frames", type=int, default=40, help="poses along one expert drive")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds; each variant keeps its best")
    parser.add_argument("--resolutions", type=int, nargs="+", default=[64, 84, 128])
    args = parser.parse_args(argv)
    if args.frames < 1 or args.rounds < 1:
        raise SystemExit("--frames and --rounds must be >= 1")
    from envs.hallway import meshes as legacy  # main's builder: one whole-face mesh per textured box

    poses, env = expert_poses(args.world, args.frames)
    base = env.unwrapped
    prims, now_light = base._scene()
    shadows = camera.Lighting(**{**now_light.to_dict(), "shadows": True})
    no_shadows = camera.Lighting(**{**now_light.to_dict(), "shadows": False})
    flat = [dataclasses.replace(p, texture=None) for p in prims]
    tile = TILE_EDGE_M
    folder = Path(tempfile.mkdtemp(prefix="render-speed-"))
    # name: (client, lighting, reference name or None)
    variants = {
        "before": (_client(lambda c: legacy.build_scene(c, prims)), shadows, None),
        "before, no shadows": (_client(lambda c: legacy.build_scene(c, prims)), no_shadows, "before"),
        "now": (base.client_id, base.lighting, "before"),
        "now + shadows": (base.client_id, shadows, "now"),
        "now, whole faces": (_client(lambda c: boxmesh.build_scene(c, prims)), base.lighting, "now"),
        "textures x0.5": (_client(lambda c: boxmesh.build_scene(c, prims, tile, resampled_textures(folder, 0.5))),
                          base.lighting, "now"),
        "textures x2": (_client(lambda c: boxmesh.build_scene(c, prims, tile, resampled_textures(folder, 2.0))),
                        base.lighting, "now"),
        "flat: a body per prim": (_client(lambda c: boxmesh.build_scene(c, flat, tile)), no_shadows, None),
        "flat: a body per colour": (_client(lambda c: merged_by_colour(c, flat, tile)), no_shadows,
                                    "flat: a body per prim"),
    }
    bodies = {name: pybullet.getNumBodies(physicsClientId=client) for name, (client, _, _) in variants.items()}
    rows = []
    for resolution in args.resolutions:
        frames = {name: _frames(client, poses, base.rig, resolution, light)[0]
                  for name, (client, light, _) in variants.items()}
        best = {name: [math.inf, math.inf] for name in variants}
        for _ in tqdm(range(args.rounds), desc=f"render {resolution} px", leave=False):
            for name, (client, light, _) in variants.items():
                _, cpu_s, wall_s = _frames(client, poses, base.rig, resolution, light)
                best[name] = [min(best[name][0], cpu_s), min(best[name][1], wall_s)]
        for name, (_, _, ref) in variants.items():
            fps_cpu, fps_wall = len(poses) / best[name][0], len(poses) / best[name][1]
            if ref is None:
                rows.append((resolution, name, bodies[name], fps_cpu, fps_wall, "", "", "", ""))
                continue
            diff = np.abs(frames[name].astype(np.int16) - frames[ref].astype(np.int16))
            rows.append((resolution, name, bodies[name], fps_cpu, fps_wall, ref, best[ref][0] / best[name][0],
                         diff.mean() / 255.0, (diff.max(axis=-1) > 0).mean()))
    env.close()
    for client, _, _ in variants.values():
        if client != base.client_id:
            builder.close_client(client)

    print(f"{args.world}, rig {base.rig.name}, {len(poses)} poses along one expert drive, best of {args.rounds} "
          f"interleaved rounds; frames/s from this process's CPU time (wall time beside it: the machine may be shared)")
    print("| px | variant | bodies | frames/s CPU | frames/s wall | vs | speed-up (CPU) | mean abs diff /255 | pixels changed |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for resolution, name, n_bodies, fps_cpu, fps_wall, ref, speedup, mad, changed in rows:
        extra = (f"{ref} | {speedup:.2f}x | {mad:.4f} | {changed:.4f}" if ref else "- | - | - | -")
        print(f"| {resolution} | {name} | {n_bodies} | {fps_cpu:.0f} | {fps_wall:.0f} | {extra} |")
    by = {(r[0], r[1]): r for r in rows}
    for resolution in args.resolutions:
        now, before = by[(resolution, "now")], by[(resolution, "before")]
        print(f"{resolution} px: now {now[3]:.0f} frames/s vs before {before[3]:.0f} (CPU): {now[6]:.2f}x; "
              f"picture: mean abs diff {now[7]:.4f}, {now[8]:.1%} of pixels changed")
    if 84 in args.resolutions:
        fps = by[(84, "now")][3]
        verdict = "met" if fps >= TARGET_FPS_84 else "NOT met"
        print(f"road render at 84 px: {fps:.0f} frames/s (CPU time), target >= {TARGET_FPS_84:.0f}: {verdict}")
    return 0
