"""One setting changed, read against the folder it was changed from: every entry both results folders hold,
paired by seed, per split.

A probe reruns some entries of a suite with one ``--set`` changed, into its own results folder. Seed s of an
entry meets the same encoder draw and the same evaluation spawns in both folders, so the change's effect on
that entry is the per-seed difference, paired over seeds (:func:`benchmarks.analysis.metrics.compare`), the
same statistic the claims use. The baseline is read on the probe's worlds only (a probe may evaluate fewer).

    python -m benchmarks.analysis.probe /tmp/probe/matched/standard results/mismatch/standard \\
        --out results/entropy-probe-road/differences

writes ``OUT.csv`` and ``OUT.md``: changed minus baseline per entry, split and metric (Hausdorff and progress
[m], parked share), negative Hausdorff: the change brought the entry closer to the expert path.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.analysis.differences import BETTER, DIFFERENCE_COLUMNS, WORSE, difference_row
from benchmarks.analysis.metrics import compare, seed_scores
from benchmarks.analysis.tables import read_summary, to_markdown
from benchmarks.experiment.store import Layout, StoreError
from core.atomic import atomic_write_text

PROBE_VALUES = ("hausdorff_m", "progress_m", "parked")
"""What a probe compares: the distance to the expert path, how far along the route, and the parked share."""
HIGHER_IS_BETTER = frozenset({"progress_m"})
"""Values whose verdict reads *better* where the change raised them (the claims' verdicts read lower as better)."""
PROBE_COLUMNS = ["value", "changed_mean", "baseline_mean"] + DIFFERENCE_COLUMNS
"""``changed_mean``, ``baseline_mean``: each side's mean over the seeds both hold; the ``_m`` columns are in
``value``'s units (a share for ``parked``)."""


def _read_as_improvement(row: dict, value: str) -> dict:
    """``row``'s verdicts with *better* and *worse* swapped where ``value`` is :data:`HIGHER_IS_BETTER`."""
    if value not in HIGHER_IS_BETTER:
        return row
    swap = {BETTER: WORSE, WORSE: BETTER}
    return {**row, "verdict": swap.get(row["verdict"], row["verdict"]),
            "unpaired_verdict": swap.get(row["unpaired_verdict"], row["unpaired_verdict"])}


def probe_differences(changed: pd.DataFrame, baseline: pd.DataFrame, values: Sequence[str] = PROBE_VALUES,
                      seed: int = 0) -> pd.DataFrame:
    """Changed minus baseline for every (split, algorithm, condition) both summaries hold, on the changed
    summary's worlds and the seeds both hold: :data:`PROBE_COLUMNS` (``learner``: the entry's algorithm,
    ``against``: ``baseline``; the verdict reads *better* for a lower value, a higher one for progress).

    changed, baseline: episode rows (``algorithm, condition, world, split, seed`` and each of ``values``)."""
    baseline = baseline[baseline["world"].isin(set(changed["world"]))]
    groups = dict(list(baseline.groupby(["split", "algorithm", "condition"], sort=False)))
    pairs = []  # (split, algorithm, condition), changed rows, baseline rows: each on the seeds both hold
    for key, rows in changed.groupby(["split", "algorithm", "condition"], sort=True):
        other = groups.get(key)
        seeds = set(rows["seed"]) & set(other["seed"]) if other is not None else set()
        if seeds:
            pairs.append((key, rows[rows["seed"].isin(seeds)], other[other["seed"].isin(seeds)]))
    out = []
    for value in values:
        if value not in changed.columns or value not in baseline.columns:
            continue
        for (split, algorithm, condition), rows, other in pairs:
            a, b = seed_scores(rows, value), seed_scores(other, value)
            out.append({"value": value, "changed_mean": float(np.nanmean(a.per_seed())),
                        "baseline_mean": float(np.nanmean(b.per_seed())), "where": split, "learner": algorithm,
                        "condition": condition, "against": "baseline",
                        **_read_as_improvement(difference_row(compare(a, b, seed=seed)), value)})
    return pd.DataFrame(out, columns=PROBE_COLUMNS)


def probe_markdown(table: pd.DataFrame, changed: Path, baseline: Path) -> str:
    """The table as markdown under a line naming both folders."""
    shown = table[["value", "where", "learner", "condition", "n_seeds", "changed_mean", "baseline_mean", "diff_m",
                   "ci_low_m", "ci_high_m", "verdict"]].copy()
    for column in ("changed_mean", "baseline_mean", "diff_m", "ci_low_m", "ci_high_m"):
        shown[column] = shown[column].map(lambda x: f"{x:.3f}")
    return (f"`{changed}` (changed) minus `{baseline}` (baseline), per entry and split, paired over seeds with "
            "the 95% interval the claims use, on the seeds both hold (`verdict`: *better* is a lower Hausdorff "
            "distance or parked share, a longer progress).\n\n" + to_markdown(shown))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.analysis.probe",
                                     description="A probe folder's entries minus the same entries of the folder "
                                                 "it changed one setting of, paired by seed.")
    parser.add_argument("changed", type=Path, help="the probe's results folder")
    parser.add_argument("baseline", type=Path, help="the folder it was changed from, e.g. results/mismatch/standard")
    parser.add_argument("--out", type=Path, default=None, help="write OUT.csv and OUT.md (default: print)")
    args = parser.parse_args(argv)
    try:
        changed, baseline = (read_summary(Layout(folder)) for folder in (args.changed, args.baseline))
    except StoreError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    table = probe_differences(changed, baseline)
    if table.empty:
        print(f"error: {args.changed} and {args.baseline} share no entry on a split; a probe reruns entries of "
              "the baseline's suite (--only) on some of its worlds", file=sys.stderr)
        return 2
    markdown = probe_markdown(table, args.changed, args.baseline)
    if args.out is None:
        print(markdown)
        return 0
    atomic_write_text(args.out.with_suffix(".csv"), table.to_csv(index=False))
    atomic_write_text(args.out.with_suffix(".md"), markdown)
    print(args.out.with_suffix(".md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
