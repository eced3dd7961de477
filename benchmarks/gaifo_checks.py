"""What the harness adds to GAIfO: the scale of the frame shift D's inputs are augmented by.

``python -m benchmarks.gaifo_checks --profile standard``: how far a 4 px shift moves the latent of each RAE
draw, next to one control step of the expert's motion (:func:`algorithms.gaifo.augment.shift_vs_motion`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path


def main(argv: Sequence[str] | None = None) -> int:
    """Print (and with --out write) how far a shift moves the latent next to one control step of motion."""
    from algorithms.common.rae import load_or_train_rae
    from algorithms.gaifo.augment import shift_vs_motion
    from benchmarks.profiles import get_profile, parse_set, resolve_config
    from core.atomic import write_json
    from envs.demos import cached_demo, load_demo

    parser = argparse.ArgumentParser(prog="python -m benchmarks.gaifo_checks", description=main.__doc__)
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--worlds", default="voila/Road-01-v0,voila/Road-02-v0")
    parser.add_argument("--rae-seeds", default="0", help="comma-separated RAE draws (rae_seed + s)")
    parser.add_argument("--shift-px", type=int, default=4)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--out", default=None, help="write the rows as JSON here")
    args = parser.parse_args(argv)
    get_profile(args.profile)
    config = resolve_config(args.profile, parse_set(args.set), domain="road")
    worlds = [w.strip() for w in args.worlds.split(",") if w.strip()]
    rows = []
    for s in (int(x) for x in args.rae_seeds.split(",")):
        encoder = load_or_train_rae(worlds, "car", config.rae, seed=config.rae_seed + s)
        for world in worlds:
            path = cached_demo(world, "car", resolution=config.rae.resolution_px, seed=config.demo.seed,
                               run_up_m=config.demo.run_up_m, lossless=True)
            frames = load_demo(path, resolution=encoder.resolution_px).frames
            row = {"rae_seed": config.rae_seed + s, "world": world,
                   **shift_vs_motion(encoder, frames, args.shift_px)}
            rows.append(row)
            print(json.dumps(row))
    if args.out:
        write_json(Path(args.out), rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
