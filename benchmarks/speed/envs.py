"""Env step throughput vs the bare pybullet render of the same frame, measured in the same run.

    python -m benchmarks.speed envs [--steps 60] [--resolutions 64 84 128]

One row per (world domain, lidar on/off, resolution): the full ``env.step`` (expert action, simulator,
render, bookkeeping) beside ``camera.render`` of the same pose in the same pybullet client. The last line
is the worst ratio step time / render time; the target is <= 1.3x (simulator and bookkeeping stay small).
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numpy as np
from tqdm import tqdm

import envs  # noqa: F401  (registers the worlds)
from envs import registry
from envs.scene import camera

TARGET_RATIO = 1.3


def _measure(world_id: str, resolution: int, lidar: bool, steps: int, rounds: int = 3) -> tuple[float, float]:
    """(env steps/s, bare renders/s): best of ``rounds`` alternating blocks (the CPU is shared, so noisy)."""
    env = gymnasium.make(world_id, resolution=resolution, lidar=lidar)
    base = env.unwrapped
    env.reset(seed=0)
    best_step, best_render = float("inf"), float("inf")
    for _ in range(rounds):
        poses = []
        start = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, info = env.step(base.expert_action())
            poses.append(info["pose"])
            if terminated or truncated:
                env.reset()
        best_step = min(best_step, time.perf_counter() - start)
        start = time.perf_counter()
        for pose in poses:  # the same frames, rendered bare
            view = camera.view_matrix(float(pose[0]), float(pose[1]), float(pose[2]), base.rig)
            camera.render(base.client_id, view, base.rig, resolution, base.lighting)
        best_render = min(best_render, time.perf_counter() - start)
    env.close()
    return steps / best_step, steps / best_render


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed envs", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--resolutions", type=int, nargs="+", default=[64, 84, 128])
    args = parser.parse_args(argv)
    cases = [(registry.world_ids(domain="road")[0], False)]
    hallway = registry.world_ids(domain="hallway")
    if hallway:
        cases += [(hallway[0], False), (hallway[0], True)]
    else:
        print("(no hallway worlds registered: hallway rows skipped)")
    rows = []
    grid = [(w, lid, r) for w, lid in cases for r in args.resolutions]
    for world_id, lidar, resolution in tqdm(grid, desc="envs speed", leave=False):
        env_fps, render_fps = _measure(world_id, resolution, lidar, args.steps)
        rows.append((world_id, lidar, resolution, env_fps, render_fps, render_fps / env_fps))
    print(f"{'world':24s} {'lidar':5s} {'px':>4s} {'env steps/s':>12s} {'bare render/s':>14s} {'ratio':>6s}")
    for world_id, lidar, resolution, env_fps, render_fps, ratio in rows:
        print(f"{world_id:24s} {str(lidar):5s} {resolution:4d} {env_fps:12.1f} {render_fps:14.1f} {ratio:6.2f}")
    worst = max(r[-1] for r in rows)
    print(f"ratio (worst env step time / bare render time): {worst:.2f}x "
          f"(target <= {TARGET_RATIO}x, mean {np.mean([r[-1] for r in rows]):.2f}x)")
    return 0
