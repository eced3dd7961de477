"""What the harness adds to both GAIfO entries (``gaifo``, ``gaifo-sac``): the discriminator's reward ranked
on a fixed bank of rollouts after every round, further demonstrations (``gaifo.n_demos``), and the scale of
the frame shift D's inputs are augmented by.

- :func:`bank_reward_check`: D's per-episode return on :mod:`benchmarks.diagnostics.reward_bank`'s rollouts of every
  training track (the road recipe: the expert from spawn seed 1000; the expert with steering noise of std
  0.5 / 1 / 2; the expert's path 1 m and 2 m to the left; parked after 25% and 50% of the route, about 20 m
  and 40 m; holding the controls; random actions), scored as :func:`benchmarks.diagnostics.rewards.discriminator_run`
  scores it (a crash's fixed-length absorbing tail included) and ranked against the true progress by
  Kendall's tau (:func:`benchmarks.diagnostics.rewards.kendall_tau`). A D that ranks the bank wrongly is visible
  before any policy is evaluated. Logged after every round as ``gaifo/bank_tau`` (mean over the tracks)
  and ``gaifo/bank_tau_<track>``; the cell's ``meta.json`` keeps them all (``reward_checks``).
- :func:`gaifo_demo_paths`: the driver's demonstration of each training world plus ``gaifo.n_demos - 1``
  expert runs from further spawns of it (demo seed + k, no run-up), same camera, lossless at the policy's
  resolution.
- ``python -m benchmarks.diagnostics.gaifo_checks --profile standard``: how far a 4 px shift moves the latent of each
  RAE draw, next to one control step of the expert's motion (:func:`algorithms.gaifo.augment.shift_vs_motion`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def track_slug(world_id: str) -> str:
    """``voila/Road-01-v0`` -> ``road01``."""
    return world_id.split("/")[-1].rsplit("-v", 1)[0].replace("-", "").lower()


def bank_reward_check(config: Any, train_worlds: Sequence[str], encoder: Any, progress: bool = False
                      ) -> Callable[[Any], dict[str, float]]:
    """A reward check for :class:`algorithms.gaifo.train.GaifoTrainer` (and gaifo-sac's): the banks of
    ``train_worlds`` (built once and cached, :func:`benchmarks.diagnostics.reward_bank.cached_bank`), their latents
    encoded once here, scored by :func:`bank_scores` after every round."""
    from benchmarks.diagnostics.reward_bank import cached_bank, recipe_for

    banks = []
    for world in train_worlds:
        bank = cached_bank(recipe_for(world, reward_px=config.voila.reward.resolution_px,
                                      policy_px=encoder.resolution_px), progress=progress)
        banks.append((world, bank, {r.name: encoder.encode(r.policy_frames) for r in bank.rollouts}))
    return lambda disc: bank_scores(disc, banks)


def bank_scores(disc: Any, banks: Sequence[tuple[str, Any, dict[str, np.ndarray]]]) -> dict[str, float]:
    """D's ranking of each bank: ``bank_tau_<track>`` (Kendall's tau of D's episode returns against the true
    progress), ``bank_expert_rank_<track>`` (the expert's rank by D's return, 1 = best) and ``bank_tau`` (the
    mean tau over the tracks). banks: (world id, Bank, rollout name -> latents float [N, L]) per track.
    disc: a DiscriminatorTrainer (``config``, ``reward(transitions)``)."""
    from benchmarks.diagnostics.rewards import discriminator_run, kendall_tau

    out: dict[str, float] = {}
    taus = []
    for world, bank, latents in banks:
        returns = np.array([discriminator_run(disc, latents[r.name], r, bank.time_limit_steps).episode_return
                            for r in bank.rollouts])
        tau, _ = kendall_tau(returns, np.array([r.true_progress_m for r in bank.rollouts]))
        taus.append(tau)
        slug = track_slug(world)
        out[f"bank_tau_{slug}"] = tau
        expert = next(i for i, r in enumerate(bank.rollouts) if r.kind == "expert")
        out[f"bank_expert_rank_{slug}"] = float(1 + np.sum(returns > returns[expert]))
    out["bank_tau"] = float(np.nanmean(taus)) if np.isfinite(taus).any() else float("nan")
    return out


def gaifo_demo_paths(ctx: Any) -> list[Path]:
    """The cell's demonstrations (one per training world, as the driver prepared them) followed by
    ``gaifo.n_demos - 1`` more per world: expert runs from spawn seeds ``demo.seed + k`` without run-up,
    filmed by the same camera (the driver's demo's sidecar names it), lossless at the policy's resolution."""
    from envs.demos import cached_demo

    paths = list(ctx.demo_path_list())
    n_demos = int(ctx.config.gaifo.n_demos)
    if n_demos <= 1:
        return paths
    extra = []
    for world, path in zip(ctx.train_worlds, list(paths), strict=True):
        sidecar = json.loads(Path(path).with_suffix(".poses.json").read_text())
        rig = sidecar.get("rig_config") or sidecar["rig"]
        for k in range(1, n_demos):
            extra.append(cached_demo(world, rig, resolution=ctx.config.rae.resolution_px,
                                     seed=ctx.config.demo.seed + k, lossless=True))
    return paths + extra


def main(argv: Sequence[str] | None = None) -> int:
    """Print (and with --out write) how far a shift moves the latent next to one control step of motion."""
    from algorithms.common.rae import load_or_train_rae
    from algorithms.gaifo.augment import shift_vs_motion
    from benchmarks.experiment.profiles import get_profile, parse_set, resolve_config
    from core.atomic import write_json
    from envs.demos import cached_demo, load_demo

    parser = argparse.ArgumentParser(prog="python -m benchmarks.diagnostics.gaifo_checks", description=main.__doc__)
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
