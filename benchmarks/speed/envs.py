"""Env step throughput vs the bare pybullet render of the same frame, measured in the same run.

    python -m benchmarks.speed envs [--steps 60] [--resolutions 64 84 128]

One row per (world domain, lidar on/off, resolution): the full ``env.step`` (expert action, simulator,
render, bookkeeping) beside ``camera.render`` of the same pose in the same pybullet client, from wall time
and from this process's CPU time (on a shared machine wall time also counts the neighbours). The last
line is the worst ratio step time / render time (wall); the target is <= 1.3x (simulator and bookkeeping
stay small).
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


def _measure(world_id: str, resolution: int, lidar: bool, steps: int, rounds: int = 3) -> dict[str, float]:
    """Env steps/s and bare renders/s, from wall time and from this process's CPU time: best of ``rounds``
    alternating blocks (the CPU is shared, so noisy; CPU time leaves out the time other processes take)."""
    env = gymnasium.make(world_id, resolution=resolution, lidar=lidar)
    base = env.unwrapped
    env.reset(seed=0)
    best = {"step_wall": float("inf"), "step_cpu": float("inf"), "render_wall": float("inf"), "render_cpu": float("inf")}
    for _ in range(rounds):
        poses = []
        wall, cpu = time.perf_counter(), time.process_time()
        for _ in range(steps):
            _, _, terminated, truncated, info = env.step(base.expert_action())
            poses.append(info["pose"])
            if terminated or truncated:
                env.reset()
        best["step_wall"] = min(best["step_wall"], time.perf_counter() - wall)
        best["step_cpu"] = min(best["step_cpu"], time.process_time() - cpu)
        wall, cpu = time.perf_counter(), time.process_time()
        for pose in poses:  # the same frames, rendered bare
            view = camera.view_matrix(float(pose[0]), float(pose[1]), float(pose[2]), base.rig)
            camera.render(base.client_id, view, base.rig, resolution, base.lighting)
        best["render_wall"] = min(best["render_wall"], time.perf_counter() - wall)
        best["render_cpu"] = min(best["render_cpu"], time.process_time() - cpu)
    env.close()
    return {key: steps / seconds for key, seconds in best.items()}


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
        fps = _measure(world_id, resolution, lidar, args.steps)
        rows.append((world_id, lidar, resolution, fps, fps["render_wall"] / fps["step_wall"],
                     fps["render_cpu"] / fps["step_cpu"]))
    print(f"{'world':24s} {'lidar':5s} {'px':>4s} {'env steps/s':>12s} {'bare render/s':>14s} {'ratio':>6s} "
          f"{'CPU: steps/s':>13s} {'render/s':>9s} {'ratio':>6s}")
    for world_id, lidar, resolution, fps, ratio, ratio_cpu in rows:
        print(f"{world_id:24s} {str(lidar):5s} {resolution:4d} {fps['step_wall']:12.1f} {fps['render_wall']:14.1f} "
              f"{ratio:6.2f} {fps['step_cpu']:13.1f} {fps['render_cpu']:9.1f} {ratio_cpu:6.2f}")
    print(f"CPU-time ratio (worst env step / bare render, this process's CPU time; robust on a shared machine): "
          f"{max(r[-1] for r in rows):.2f}x (mean {np.mean([r[-1] for r in rows]):.2f}x)")
    worst = max(r[-2] for r in rows)
    print(f"ratio (worst env step time / bare render time): {worst:.2f}x "
          f"(target <= {TARGET_RATIO}x, mean {np.mean([r[-2] for r in rows]):.2f}x)")
    return 0
