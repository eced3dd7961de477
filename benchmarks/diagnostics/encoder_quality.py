"""How good one draw of the shared encoder is, measured without RL.

The policy sees the world only through the frozen latent, so a draw that does not hold where the car is on
its route cannot be driven well whatever the reward. Two measures, on frames the encoder never trained on
(random-action rollouts from other seeds than its own, on the training worlds and on held-out worlds):

- reconstruction error (mean squared error per pixel in [0, 1], as the RAE trains);
- linear probes: ridge regression from the latent ``z_t`` and from the policy's stacked input
  ``[z_t, z_{t-1}, a_{t-1}]`` to the car's pose relative to its route (lateral offset [m], heading [rad]
  relative to the route's direction, speed [m/s]); R^2 on held-out episodes (fitted on the others, the ridge
  penalty chosen per target on the fitting half).

    python -m benchmarks.diagnostics.encoder_quality --suite mismatch --profile standard --seeds 0,1,2 --out DIR
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.experiment.encoders import POSE_TARGETS, quality_columns
from core.atomic import atomic_write_text

PROBE_SEED_OFFSET = 1_000_003
"""Probe rollouts start from ``encoder seed + this``: never the episodes the RAE collected its frames from."""
RIDGE_ALPHAS = (0.1, 1.0, 10.0, 100.0, 1000.0)
"""Ridge penalties tried on standardised inputs; each target takes the one that predicts best on episodes
of the fitting half it was not fitted on (a probe that overfits 100+ latent dimensions reads as a bad draw)."""


@dataclasses.dataclass(frozen=True)
class ProbeRecipe:
    """Which frames a draw is measured on (part of what a quality record says it measured)."""

    frames_per_world: int = 300
    max_episode_steps: int = 60
    seed: int = 0

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def for_frames(cls, frames_per_world: int) -> ProbeRecipe:
        """``frames_per_world`` frames in episodes short enough for at least four per world, so that both
        halves of the held-out split have episodes (a few probe frames, as in ``smoke``, still give an R^2)."""
        return cls(frames_per_world=frames_per_world, max_episode_steps=min(60, max(5, frames_per_world // 4)))


@dataclasses.dataclass(frozen=True)
class ProbeFrames:
    """Frames with the pose targets of the car that saw them.

    frames uint8 [N, R, R, 3]; targets float64 [N, 3] (:data:`POSE_TARGETS`); actions float32 [N, 2] (the
    action taken *before* frame i, zeros at a reset); episode int [N] (a global episode counter);
    previous int [N] (index of the previous frame of the same episode, i itself at a reset)."""

    frames: np.ndarray
    targets: np.ndarray
    actions: np.ndarray
    episode: np.ndarray
    previous: np.ndarray


def _wrap_rad(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def route_pose(env: Any, pose_xyyaw: np.ndarray) -> tuple[float, float]:
    """(lateral offset [m], heading [rad] relative to the route) of a pose on a road or hallway world."""
    world = env.unwrapped
    x, y, yaw = (float(v) for v in pose_xyyaw)
    if hasattr(world, "sim") and hasattr(world.sim, "lateral_offset_m"):  # road: the lane runs along +x
        return float(world.sim.lateral_offset_m([x, y])), _wrap_rad(yaw)
    route = world.floor.route  # hallway: the patrol loop
    s_m, lateral_m = route.project(np.array([x, y]))
    tangent = route.tangent_at(s_m)
    return float(lateral_m), _wrap_rad(yaw - math.atan2(tangent[1], tangent[0]))


def collect_probe_frames(world_ids: Sequence[str], rig: Any, resolution_px: int, seed: int,
                         recipe: ProbeRecipe = ProbeRecipe(), render_px: int | None = None) -> ProbeFrames:
    """Random-action rollouts (seeded) of each world until ``recipe.frames_per_world`` frames each; frames
    made as the encoder's policy sees them (``render_px``: :attr:`algorithms.common.rae.RAEConfig.render_px`)."""
    import gymnasium

    import envs  # noqa: F401  (registers the worlds)

    frames, targets, actions, episode, previous = [], [], [], [], []
    n_episode = 0
    for wi, world_id in enumerate(world_ids):
        env = gymnasium.make(world_id, rig=rig, resolution=resolution_px, render_resolution=render_px,
                             max_episode_steps=recipe.max_episode_steps)
        env.action_space.seed(seed + PROBE_SEED_OFFSET + wi)
        try:
            taken = 0
            while taken < recipe.frames_per_world:
                obs, info = env.reset(seed=seed + PROBE_SEED_OFFSET + 7919 * wi + n_episode)
                last_action, prev = np.zeros(2, np.float32), len(frames)
                done = False
                while not done and taken < recipe.frames_per_world:
                    lateral_m, heading_rad = route_pose(env, info["pose"])
                    previous.append(prev)
                    prev = len(frames)
                    frames.append(np.asarray(obs, np.uint8))
                    targets.append((lateral_m, heading_rad, float(info["speed_mps"])))
                    actions.append(last_action)
                    episode.append(n_episode)
                    taken += 1
                    last_action = np.asarray(env.action_space.sample(), np.float32)
                    obs, _, terminated, truncated, info = env.step(last_action)
                    done = terminated or truncated
                n_episode += 1
        finally:
            env.close()
    return ProbeFrames(np.stack(frames), np.asarray(targets, np.float64), np.stack(actions),
                       np.asarray(episode), np.asarray(previous))


def ridge_r2(x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, y_test: np.ndarray,
             alpha: float = 1.0) -> np.ndarray:
    """R^2 [T] on the test rows of a ridge regression x [N, D] -> y [N, T] fitted on the train rows.

    Inputs are standardised with the train rows' mean and spread (a constant input column is dropped);
    R^2 = 1 - SS_res / SS_tot against the test rows' own mean, so 0 is "no better than a constant" and a
    probe can be negative."""
    from scipy.linalg import solve

    mean, std = x_train.mean(axis=0), x_train.std(axis=0)
    keep = std > 1e-12
    a = (x_train[:, keep] - mean[keep]) / std[keep]
    b = (x_test[:, keep] - mean[keep]) / std[keep]
    y_mean = y_train.mean(axis=0)
    weights = solve(a.T @ a + alpha * np.eye(a.shape[1]), a.T @ (y_train - y_mean), assume_a="pos")
    residual = y_test - (b @ weights + y_mean)
    total = ((y_test - y_test.mean(axis=0)) ** 2).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(total > 0, 1.0 - (residual ** 2).sum(axis=0) / total, np.nan)


def chosen_alphas(x: np.ndarray, y: np.ndarray, episode: np.ndarray,
                  alphas: Sequence[float] = RIDGE_ALPHAS) -> np.ndarray:
    """Per target [T], the penalty of ``alphas`` with the best R^2 across two folds of episodes of (x, y)."""
    fold = (episode // 2) % 2 == 1
    scores = np.array([np.nanmean([ridge_r2(x[fold == f], y[fold == f], x[fold != f], y[fold != f], a)
                                   for f in (False, True)], axis=0) for a in alphas])  # [A, T]
    return np.asarray(alphas)[np.nanargmax(np.nan_to_num(scores, nan=-np.inf), axis=0)]


def probe_r2(latents: np.ndarray, data: ProbeFrames) -> dict[str, dict[str, float]]:
    """{input: {target: R^2}} for ``latent`` (z_t) and ``stacked`` ([z_t, z_{t-1}, a_{t-1}]) inputs.

    latents float [N, L] of ``data.frames``. Held out: every other episode; the penalty per target is
    chosen on the other half (:func:`chosen_alphas`), then refitted on all of it."""
    stacked = np.concatenate([latents, latents[data.previous], data.actions], axis=1)
    test = data.episode % 2 == 1
    out = {}
    for name, x in (("latent", latents), ("stacked", stacked)):
        x = x.astype(np.float64)
        alphas = chosen_alphas(x[~test], data.targets[~test], data.episode[~test])
        fit_y, test_y = data.targets[~test], data.targets[test]
        r2 = [ridge_r2(x[~test], fit_y[:, [t]], x[test], test_y[:, [t]], a)[0] for t, a in enumerate(alphas)]
        out[name] = {t: float(v) for t, v in zip(POSE_TARGETS, r2, strict=True)}
    return out


def reconstruction_mse(encoder_dir: Path, frames: np.ndarray) -> float:
    """Mean squared error per pixel (in [0, 1]) of the cached RAE at ``encoder_dir`` on frames [N, R, R, 3]."""
    import json

    import torch

    from algorithms.common import rae_nets
    from algorithms.common.rae import RAEConfig, reconstruction_loss

    config = RAEConfig.from_dict(json.loads((encoder_dir / "config.json").read_text()))
    encoder, decoder = rae_nets.build(config.arch, config.resolution_px, config.latent_dim)
    state = torch.load(encoder_dir / "model.pt", map_location="cpu", weights_only=True)
    encoder.load_state_dict(state["encoder"])
    decoder.load_state_dict(state["decoder"])
    return float(reconstruction_loss(encoder.eval(), decoder.eval(), frames))


def measure_encoder(encoder: Any, train_worlds: Sequence[str], heldout_worlds: Sequence[str], rig: Any,
                    seed: int, recipe: ProbeRecipe = ProbeRecipe()) -> dict[str, Any]:
    """The quality record of one draw: per world set (``train``, ``heldout``), reconstruction MSE and the
    probes' R^2 (:func:`probe_r2`); plus what was measured (recipe, frame counts)."""
    record: dict[str, Any] = {"recipe": recipe.to_dict(), "ridge_alphas": list(RIDGE_ALPHAS),
                              "targets": list(POSE_TARGETS)}
    for name, worlds in (("train", train_worlds), ("heldout", heldout_worlds)):
        if not worlds:
            continue
        data = collect_probe_frames(worlds, rig, encoder.resolution_px, seed, recipe,
                                    render_px=getattr(encoder, "render_px", None))
        latents = encoder.encode(data.frames)
        record[name] = {"worlds": list(worlds), "n_frames": int(len(data.frames)),
                        "n_episodes": int(data.episode.max() + 1 - data.episode.min()),
                        "reconstruction_mse": reconstruction_mse(Path(encoder.path), data.frames),
                        "probe_r2": probe_r2(latents, data)}
    return record


def cached_quality(encoder: Any, train_worlds: Sequence[str], heldout_worlds: Sequence[str], rig: Any,
                   seed: int, recipe: ProbeRecipe = ProbeRecipe()) -> dict[str, Any]:
    """:func:`measure_encoder`, kept as ``quality.json`` beside the cached encoder (measured once per draw,
    recipe and worlds)."""
    from core.atomic import write_json

    path = Path(encoder.path) / "quality.json"
    want = {"recipe": recipe.to_dict(), "train_worlds": list(train_worlds), "heldout_worlds": list(heldout_worlds),
            "seed": seed}
    if path.is_file():
        import json

        try:
            old = json.loads(path.read_text())
            if old.get("measured_with") == want:
                return old
        except (json.JSONDecodeError, UnicodeDecodeError):
            pass  # damaged: measured again below
    record = {**measure_encoder(encoder, train_worlds, heldout_worlds, rig, seed, recipe), "measured_with": want}
    write_json(path, record)
    return record


# -- the pose-probe gate ------------------------------------------------------------------------------
GATE_PROBE = ("heldout", "stacked", "lateral_m")
"""What the gate reads: R^2 of the lateral offset from the policy's stacked input on held-out frames (the
probe that told draws apart, ``results/encoder-quality/``); the training worlds' probe if none are held out."""
GATE_SEED_STRIDE = 1000
"""A redraw of RAE seed s uses s + k * this (k = 1, 2, ...): clear of the per-seed draws s + 0..seeds-1."""


def gate_score(record: dict[str, Any] | None) -> float:
    """The gated probe's R^2 in a quality record (NaN when it was not measured)."""
    record = record or {}
    where, kind, target = GATE_PROBE
    part = record.get(where) or record.get("train") or {}
    return float((part.get("probe_r2") or {}).get(kind, {}).get(target, math.nan))


def gate_seeds(rae_seed: int, tries: int) -> list[int]:
    """The RAE seeds a gated draw may try, in order: ``rae_seed`` first."""
    return [rae_seed + k * GATE_SEED_STRIDE for k in range(tries)]


def gated_draw(draw: Any, rae_seed: int, min_r2: float, tries: int, say: Any = print) -> dict[str, Any]:
    """The first draw whose gated probe reaches ``min_r2``, trying :func:`gate_seeds` in order.

    ``draw(seed)`` trains or loads one draw and returns its spec (with ``quality``, ``key``, ``sha256``);
    the returned spec carries ``gate``: the threshold, every draw tried (seed, key, sha256, R^2) and whether
    one passed. When none passes, the draw with the highest R^2 is used and the run says so: the gate makes
    a bad draw visible and rarer, it never stops a suite."""
    tried, specs = [], []
    seeds = gate_seeds(rae_seed, tries)
    for k, seed in enumerate(seeds):
        spec = draw(seed)
        score = gate_score(spec.get("quality"))
        tried.append({"seed": seed, "key": spec["key"], "sha256": spec["sha256"], "r2": score})
        specs.append(spec)
        if score >= min_r2:
            break
        step = (f"redrawing with seed {seeds[k + 1]}" if k + 1 < len(seeds) else
                "no tries left: using the best draw tried")
        say(f"RAE draw {seed}: held-out lateral R^2 {score:.2f} < {min_r2:.2f} (encoder_gate_min_r2); {step}")
    scores = np.nan_to_num([t["r2"] for t in tried], nan=-np.inf)
    best = int(np.argmax(scores))
    chosen = dict(specs[best])
    chosen["gate"] = {"min_r2": min_r2, "probe": "/".join(GATE_PROBE), "tried": tried,
                      "passed": bool(tried[best]["r2"] >= min_r2)}
    return chosen


# -- python -m benchmarks.diagnostics.encoder_quality: how good each draw is ---------------------------------------------
def measure_draws(suite_name: str, profile: str, seeds: Sequence[int], frames_per_world: int, progress: bool,
                  say: Callable[[str], None] = print) -> pd.DataFrame:
    """Train (or load) the draws ``seeds`` of a suite's shared RAE under ``profile`` and measure each
    (:func:`cached_quality`): one row per draw, ``rae_seed, rae_key, rae_sha256``
    and :data:`~benchmarks.experiment.encoders.QUALITY_COLUMNS`."""
    from algorithms.common.rae import load_or_train_rae
    from benchmarks.experiment.profiles import resolve_config
    from benchmarks.experiment.store import file_sha256
    from benchmarks.experiment.suites import get_suite

    suite = get_suite(suite_name)
    config = resolve_config(profile, domain=suite.domain)
    rig = suite.provider.imitator_rig(suite.train_worlds[0])
    heldout = [w for w in suite.eval_worlds if w not in suite.train_worlds][:2]
    rows = []
    for seed in seeds:
        say(f"RAE draw {seed} of {suite.name}/{profile}: train or load, then measure")
        encoder = load_or_train_rae(list(suite.train_worlds), rig, config.rae, seed=seed, progress=progress, say=say)
        quality = cached_quality(encoder, suite.train_worlds, heldout, rig, seed,
                                 ProbeRecipe.for_frames(frames_per_world))
        rows.append({"rae_seed": seed, "rae_key": encoder.path.name,
                     "rae_sha256": file_sha256(encoder.path / "model.pt"), **quality_columns(quality)})
    return pd.DataFrame(rows)


def quality_text(table: pd.DataFrame) -> str:
    """A markdown table of the headline numbers per draw: reconstruction and the stacked-input probes."""
    lines = ["| draw | sha256 | recon MSE train / held-out | R^2 lateral train / held-out | "
             "R^2 heading train / held-out | R^2 speed train / held-out |", "|---|---|---|---|---|---|"]
    def pair(row: dict, name: str, fmt: str = ".2f") -> str:
        return f"{row[name + '_train']:{fmt}} / {row[name + '_heldout']:{fmt}}"

    for r in table.itertuples(index=False):
        row = r._asdict()
        lines.append(f"| {row['rae_seed']} | {str(row['rae_sha256'])[:8]} | {pair(row, 'recon_mse', '.4f')} | "
                     f"{pair(row, 'r2_stacked_lateral_m')} | {pair(row, 'r2_stacked_heading_rad')} | "
                     f"{pair(row, 'r2_stacked_speed_mps')} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys

    from core.quiet import import_quietly

    import_quietly("pybullet")
    parser = argparse.ArgumentParser(prog="python -m benchmarks.diagnostics.encoder_quality",
                                     description="How good each draw of a suite's shared encoder is: "
                                                 "reconstruction error and pose probes (no RL)")
    parser.add_argument("--suite", default="mismatch")
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--seeds", default="0,1,2,3,4", help="RAE draws to measure, e.g. 0,1,2 (default 0-4)")
    parser.add_argument("--frames-per-world", type=int, default=300)
    parser.add_argument("--out", type=Path, default=None, help="write quality.csv and quality.md here")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
        if not seeds or args.frames_per_world < 10:
            raise ValueError("--seeds needs at least one draw and --frames-per-world at least 10")
        table = measure_draws(args.suite, args.profile, seeds, args.frames_per_world, progress=not args.quiet)
    except (ValueError, KeyError) as err:
        print(f"error: {str(err).strip(chr(39))}", file=sys.stderr)
        return 2
    text = quality_text(table)
    print(text, end="")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out / "quality.csv", table.to_csv(index=False))
        atomic_write_text(args.out / "quality.md", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
