"""Encoder draw or learner seed? One entry's cells crossed over RAE draws and SAC seeds, and the share of their
spread each explains.

In a suite with ``encoder_per_seed`` seed s trains on RAE draw s, so the two are confounded: a seed that parks
may owe it to its draw or to SAC's own randomness. A cross runs the same entry with the draws held fixed
(``--set encoder_per_seed=false --set rae_seed=D``, ``--only-seeds S``) in folders of their own, and this module
reads every folder's cells of the entry as (draw, SAC seed) pairs: the suite's own cells give the diagonal, the
cross folders the rest. On the full grid the spread of the cells' scores splits into the draw's part, the
seed's part and what neither explains alone (their interaction; with one cell per pair it cannot be told from
noise): two-way sums of squares without replication.

    python -m benchmarks.analysis.encoder_cross results/mismatch/standard \\
        results/encoder-cross/draw-0/mismatch/standard results/encoder-cross/draw-5/mismatch/standard \\
        --entry voila:mismatched --out results/encoder-cross/cross
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.analysis.metrics import seed_scores
from benchmarks.analysis.tables import read_summary, to_markdown
from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.store import Layout, StoreError, read_json
from core.atomic import atomic_write_text

SPLITS = ("train", "heldout")


def draw_of_seed(folder: Path) -> Callable[[int], int]:
    """Training seed -> the RAE draw its cells read, by the folder's ``experiment.json`` (the config's rule:
    ``rae_seed + seed`` with ``encoder_per_seed``, else ``rae_seed``)."""
    return ExperimentConfig.from_dict(read_json(Layout(folder).experiment_json)["config"]).encoder_seed


def crossed_scores(folders: Sequence[Path], algorithm: str, condition: str) -> pd.DataFrame:
    """One row per (draw, SAC seed, split): ``rae_draw, sac_seed, split, score_m, source`` (a cell's mean over
    the split's worlds of its mean Hausdorff distance per world). A pair found in two folders must agree (a
    rerun of the same cell), else :class:`StoreError`."""
    rows = []
    for folder in folders:
        summary = read_summary(Layout(folder))
        draw = draw_of_seed(folder)
        mine = summary[(summary["algorithm"] == algorithm) & (summary["condition"] == condition)]
        for split, group in mine.groupby("split", sort=True):
            scores = seed_scores(group)  # a seed's mean over the split's worlds of its per-world means
            for seed, score in zip(scores.seeds, scores.per_seed(), strict=True):
                rows.append({"rae_draw": draw(seed), "sac_seed": seed, "split": split, "score_m": float(score),
                             "source": str(folder)})
    table = pd.DataFrame(rows, columns=["rae_draw", "sac_seed", "split", "score_m", "source"])
    for key, group in table.groupby(["rae_draw", "sac_seed", "split"]):
        if len(group) > 1 and not np.allclose(group["score_m"], group["score_m"].iloc[0], rtol=0, atol=1e-9):
            raise StoreError(f"draw {key[0]} with SAC seed {key[1]} ({key[2]}): folders disagree "
                             f"({', '.join(group['source'])}); they are not the same cell")
    return table.drop_duplicates(["rae_draw", "sac_seed", "split"], ignore_index=True)


def variance_shares(scores: pd.DataFrame, draws: Sequence[int], sac_seeds: Sequence[int]) -> pd.DataFrame:
    """Per split, the two-way sums of squares of the ``draws`` x ``sac_seeds`` grid of ``scores`` (every pair
    needed) and each part's share of the total: ``split, cells, mean_m, ss_total, share_draw, share_sac_seed,
    share_interaction``, plus the grid's row and column means."""
    out = []
    for split in SPLITS:
        here = scores[scores["split"] == split]
        grid = here.pivot_table(index="rae_draw", columns="sac_seed", values="score_m").reindex(
            index=list(draws), columns=list(sac_seeds))
        if grid.isna().any().any():
            missing = [(d, s) for d in draws for s in sac_seeds if np.isnan(grid.loc[d, s])]
            raise StoreError(f"{split}: the cross lacks (draw, SAC seed) {missing}; run those cells first")
        values = grid.to_numpy(np.float64)
        grand = values.mean()
        ss_draw = values.shape[1] * float(((values.mean(axis=1) - grand) ** 2).sum())
        ss_sac = values.shape[0] * float(((values.mean(axis=0) - grand) ** 2).sum())
        ss_total = float(((values - grand) ** 2).sum())
        shares = np.array([ss_draw, ss_sac, ss_total - ss_draw - ss_sac]) / ss_total if ss_total > 0 else [np.nan] * 3
        out.append({"split": split, "cells": int(values.size), "mean_m": grand, "ss_total": ss_total,
                    "share_draw": float(shares[0]), "share_sac_seed": float(shares[1]),
                    "share_interaction": float(shares[2]),
                    **{f"draw_{d}_mean_m": float(v) for d, v in zip(draws, values.mean(axis=1), strict=True)},
                    **{f"sac_seed_{s}_mean_m": float(v) for s, v in zip(sac_seeds, values.mean(axis=0), strict=True)}})
    return pd.DataFrame(out)


def cross_markdown(scores: pd.DataFrame, shares: pd.DataFrame, draws: Sequence[int], sac_seeds: Sequence[int],
                   entry: str) -> str:
    lines = [f"# {entry}: RAE draw x SAC seed\n",
             "Hausdorff distance to the expert path [m] (lower is better), a cell's mean over the split's worlds; "
             "rows: the RAE draw its policy read, columns: SAC's seed.\n"]
    for split in SPLITS:
        grid = scores[scores["split"] == split].pivot_table(index="rae_draw", columns="sac_seed", values="score_m")
        grid = grid.reindex(index=list(draws), columns=list(sac_seeds)).round(1)
        shown = grid.reset_index().rename(columns={"rae_draw": f"{split}: draw \\ SAC seed"})
        lines.append(to_markdown(shown.rename(columns=str)))
    lines.append("Share of the cells' spread (two-way sums of squares, one cell per pair: the interaction is not "
                 "separable from noise):\n")
    shown = shares[["split", "cells", "mean_m", "share_draw", "share_sac_seed", "share_interaction"]].copy()
    for column in ("mean_m", "share_draw", "share_sac_seed", "share_interaction"):
        shown[column] = shown[column].map(lambda v: f"{v:.2f}")
    lines.append(to_markdown(shown))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.analysis.encoder_cross",
                                     description="An entry's cells over RAE draws x SAC seeds, and the share of "
                                                 "their spread each explains.")
    parser.add_argument("dirs", nargs="+", type=Path, help="results folders holding the entry's cells")
    parser.add_argument("--entry", default="voila:mismatched", help="ALGO:CONDITION (default voila:mismatched)")
    parser.add_argument("--draws", default="0,5", help="RAE draws of the grid (default 0,5)")
    parser.add_argument("--sac-seeds", default="0,5", help="SAC seeds of the grid (default 0,5)")
    parser.add_argument("--out", type=Path, required=True, help="writes OUT.csv (cells), OUT_shares.csv, OUT.md")
    args = parser.parse_args(argv)
    try:
        algorithm, condition = args.entry.split(":", 1)
        draws = [int(d) for d in args.draws.split(",")]
        sac_seeds = [int(s) for s in args.sac_seeds.split(",")]
        scores = crossed_scores(args.dirs, algorithm, condition)
        shares = variance_shares(scores, draws, sac_seeds)
    except (ValueError, StoreError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    chosen = scores[scores["rae_draw"].isin(draws) & scores["sac_seed"].isin(sac_seeds)]
    paths = [args.out.with_suffix(".csv"), args.out.with_name(args.out.name + "_shares.csv"),
             args.out.with_suffix(".md")]
    atomic_write_text(paths[0], chosen.sort_values(["split", "rae_draw", "sac_seed"]).to_csv(index=False))
    atomic_write_text(paths[1], shares.to_csv(index=False))
    atomic_write_text(paths[2], cross_markdown(chosen, shares, draws, sac_seeds, args.entry))
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
