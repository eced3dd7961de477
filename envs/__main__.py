"""Command line for the worlds.

    python -m envs list [--json]
    python -m envs record-demo voila/Road-01-v0 --rig truck --out demo.mp4 [--resolution 128 --seed 0]
    python -m envs strip voila/Road-01-v0 voila/Road-02-v0 --rigs car truck --out strip.png [--frames 4]
    python -m envs strip voila/Road-01-v0 voila/Hallway-v0 --rigs imitator demonstrator --out strip.png

``strip`` writes a PNG with one row per (world, rig) and frames along the expert's episode in columns,
so both rigs' views of the same poses sit above each other. Unknown ids or rigs exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import sys

import cv2
import gymnasium
import numpy as np

import envs  # noqa: F401  (registers the worlds)
from envs import registry
from envs.demos import DemoError, record_demo
from envs.experts import run_reference


def _list(args) -> int:
    for world_id in registry.world_ids():
        info = registry.get_world(world_id)
        if args.json:
            print(json.dumps({"id": info.id, "domain": info.domain, "split": info.split, "rigs": list(info.rigs),
                              "imitator_rig": info.imitator_rig, "demonstrator_rig": info.demonstrator_rig}))
        else:
            print(f"{info.id:28s} {info.domain:8s} {info.split:8s} rigs: {', '.join(info.rigs)} "
                  f"(imitator {info.imitator_rig}, demonstrator {info.demonstrator_rig})")
    return 0


def _record(args) -> int:
    path = record_demo(args.world, args.rig, args.out, resolution=args.resolution, seed=args.seed)
    print(f"wrote {path} and {path.with_suffix('.poses.json')}")
    return 0


def strip_image(world_ids: list[str], rigs: list[str], n_frames: int = 4, resolution: int = 128,
                seed: int = 0) -> np.ndarray:
    """Frame strip uint8 [rows*R, n_frames*R, 3]: per world, the expert's poses rendered from every rig."""
    rows = []
    for world_id in world_ids:
        info = registry.get_world(world_id)
        # "imitator"/"demonstrator" name each world's own rigs, so road and hallway share one strip
        aliases = {"imitator": info.imitator_rig, "demonstrator": info.demonstrator_rig}
        world_rigs = [aliases.get(rig, rig) for rig in rigs]
        for rig in world_rigs:  # validate every rig before the (slow) episodes
            registry.get_rig(world_id, rig)
        env = gymnasium.make(world_id, rig=world_rigs[0], resolution=16)
        try:
            poses = run_reference(env, "expert", seed).poses
            picks = np.linspace(0, len(poses) - 1, n_frames + 1)[:-1].round().astype(int)
            base = env.unwrapped
            for rig in world_rigs:
                rows.append(np.concatenate([base.render_pose(poses[i], resolution, rig, time_s=i * base.dt_s)
                                            for i in picks], axis=1))
        finally:
            env.close()
    return np.concatenate(rows, axis=0)


def _strip(args) -> int:
    image = strip_image(args.worlds, args.rigs, n_frames=args.frames, resolution=args.resolution, seed=args.seed)
    if not cv2.imwrite(args.out, cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise DemoError(f"could not write {args.out}; give a writable path ending in .png")
    print(f"wrote {args.out} ({len(args.worlds)} worlds x {len(args.rigs)} rigs, {args.frames} frames each)")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m envs", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("list", help="list every world with its split and rigs")
    p.add_argument("--json", action="store_true", help="one JSON object per world")
    p.set_defaults(fn=_list)
    p = sub.add_parser("record-demo", help="record one expert episode as mp4 + pose sidecar")
    p.add_argument("world")
    p.add_argument("--rig", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--resolution", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(fn=_record)
    p = sub.add_parser("strip", help="PNG strip of several rigs on one or more worlds")
    p.add_argument("worlds", nargs="+")
    p.add_argument("--rigs", nargs="+", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--frames", type=int, default=4)
    p.add_argument("--resolution", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(fn=_strip)
    args = parser.parse_args(argv)
    try:
        return args.fn(args)
    except (registry.UnknownWorldError, registry.UnknownRigError, DemoError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
