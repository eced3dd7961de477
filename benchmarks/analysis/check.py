"""An independent check of a results folder: where one more seed should land, fixed before it runs, and where it
landed.

A suite's intervals are over its seeds. The test one new seed can fail is not the interval of the mean (a single
seed falls outside that often when the seeds spread) but the prediction interval for one new draw from the same
spread, ``mean +- t(0.975, n-1) x sd x sqrt(1 + 1/n)``, and the range of the seeds so far. ``predict`` writes
both for each entry and split from the folder's seeds, before the new seed runs; ``score`` reads the new seed from
a folder that holds it (a copy of the suite's folder with ``--seeds N+1``) and says, per row, whether it landed
inside each, with the mean of all the seeds.

    python -m benchmarks.analysis.check predict results/mismatch/standard --only voila \\
        --out results/independent-check/standard/prediction
    python -m benchmarks.analysis.check score results/independent-check/standard/prediction.csv \\
        /tmp/extra/mismatch/standard --seed 5 --out results/independent-check/standard/result

A seed's score on a split is its mean over the split's worlds of its mean over each world's episodes
(:meth:`benchmarks.analysis.metrics.SeedScores.per_seed`), the unit the claims' intervals are taken over.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import t

from benchmarks.analysis.metrics import paired_t_interval, seed_scores
from benchmarks.analysis.tables import read_summary, to_markdown
from benchmarks.experiment.store import Layout, StoreError
from core.atomic import atomic_write_text

PREDICTION_COLUMNS = ["algorithm", "condition", "split", "value", "seeds", "per_seed", "mean", "mean_low",
                      "mean_high", "predict_low", "predict_high", "range_low", "range_high"]
"""``prediction.csv``: per entry and split, the seeds' scores (``per_seed``: space-separated, in ``seeds``'
order), their mean with its t interval, the prediction interval for one new seed and the seeds' range."""
RESULT_COLUMNS = [*PREDICTION_COLUMNS, "new_seed", "new_value", "inside_mean_interval", "inside_range",
                  "inside_prediction", "mean_with_new"]


def prediction_interval(values: Sequence[float] | np.ndarray, confidence: float = 0.95) -> tuple[float, float]:
    """(low, high) where one new draw from the spread of ``values`` [N] lands with probability ``confidence``
    under the t model: ``mean +- t(q, N-1) * sd * sqrt(1 + 1/N)``. Needs N >= 2 (NaN otherwise)."""
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return float("nan"), float("nan")
    half = float(t.ppf(0.5 + confidence / 2, x.size - 1) * x.std(ddof=1) * np.sqrt(1 + 1 / x.size))
    return float(x.mean()) - half, float(x.mean()) + half


def predict(summary: pd.DataFrame, algorithms: Sequence[str], value: str = "hausdorff_m",
            floor: float | None = 0.0) -> pd.DataFrame:
    """Per (algorithm, condition, split) of ``algorithms`` in ``summary`` (episode rows): the
    :data:`PREDICTION_COLUMNS` from its seeds (the mean's interval: the one-sample t interval,
    :func:`benchmarks.analysis.metrics.paired_t_interval`). ``floor``: the least value the metric can take (a
    distance: 0), where the t model's intervals are cut; None leaves them as they are."""
    rows = summary[summary["algorithm"].isin(list(algorithms))]
    out = []
    for (algorithm, condition, split), group in rows.groupby(["algorithm", "condition", "split"], sort=False):
        scores = seed_scores(group, value)
        seeds, per_seed = scores.seeds, scores.per_seed()
        mean_low, mean_high = paired_t_interval(per_seed[np.isfinite(per_seed)])
        predict_low, predict_high = prediction_interval(per_seed)
        if floor is not None:
            mean_low, predict_low = max(mean_low, floor), max(predict_low, floor)
        out.append({"algorithm": algorithm, "condition": condition, "split": split, "value": value,
                    "seeds": " ".join(map(str, seeds)), "per_seed": " ".join(f"{v:.6g}" for v in per_seed),
                    "mean": float(np.nanmean(per_seed)), "mean_low": mean_low, "mean_high": mean_high,
                    "predict_low": predict_low, "predict_high": predict_high,
                    "range_low": float(np.nanmin(per_seed)), "range_high": float(np.nanmax(per_seed))})
    return pd.DataFrame(out, columns=PREDICTION_COLUMNS)


def score(prediction: pd.DataFrame, summary: pd.DataFrame, new_seed: int) -> pd.DataFrame:
    """``prediction`` (:data:`PREDICTION_COLUMNS`) with where seed ``new_seed`` of ``summary`` landed
    (:data:`RESULT_COLUMNS`); a row whose entry has no episode of that seed is a ValueError naming it."""
    out = []
    for row in prediction.to_dict("records"):
        rows = summary[(summary["algorithm"] == row["algorithm"]) & (summary["condition"] == row["condition"])
                       & (summary["split"] == row["split"])]
        new = rows[rows["seed"] == new_seed]
        if new.empty:
            raise ValueError(f"score: {row['algorithm']} {row['condition']} has no seed-{new_seed} episode on the "
                             f"{row['split']} split; run it (--seeds {new_seed + 1}) into the folder first")
        value = float(seed_scores(new, row["value"]).per_seed()[0])
        old = [float(v) for v in str(row["per_seed"]).split()]
        out.append({**row, "new_seed": new_seed, "new_value": value,
                    "inside_mean_interval": bool(row["mean_low"] <= value <= row["mean_high"]),
                    "inside_range": bool(row["range_low"] <= value <= row["range_high"]),
                    "inside_prediction": bool(row["predict_low"] <= value <= row["predict_high"]),
                    "mean_with_new": float(np.mean([*old, value]))})
    return pd.DataFrame(out, columns=RESULT_COLUMNS)


def _markdown(table: pd.DataFrame, scored: bool) -> str:
    shown = pd.DataFrame({
        "entry": table["algorithm"] + " " + table["condition"], "split": table["split"],
        "seeds": table["seeds"], "per seed [m]": [", ".join(f"{float(v):.1f}" for v in str(s).split())
                                                  for s in table["per_seed"]],
        "mean [95% t interval]": [f"{m:.1f} [{lo:.1f}, {hi:.1f}]" for m, lo, hi in
                                  zip(table["mean"], table["mean_low"], table["mean_high"], strict=True)],
        "95% prediction for one new seed": [f"[{lo:.1f}, {hi:.1f}]" for lo, hi in
                                            zip(table["predict_low"], table["predict_high"], strict=True)]})
    if scored:
        def yes(flag: bool) -> str:
            return "yes" if flag else "**no**"

        shown["new seed [m]"] = [f"{v:.1f} (seed {s})" for v, s in zip(table["new_value"], table["new_seed"],
                                                                        strict=True)]
        shown["in prediction"] = [yes(f) for f in table["inside_prediction"]]
        shown["in range"] = [yes(f) for f in table["inside_range"]]
        shown["in mean's interval"] = [yes(f) for f in table["inside_mean_interval"]]
        shown["mean with it [m]"] = [f"{v:.1f}" for v in table["mean_with_new"]]
    return to_markdown(shown)


def _write(table: pd.DataFrame, out: Path, scored: bool) -> None:
    atomic_write_text(out.with_suffix(".csv"), table.to_csv(index=False))
    atomic_write_text(out.with_suffix(".md"), _markdown(table, scored))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.analysis.check",
                                     description="Where one more seed should land (predict), and where it did (score).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("predict", help="prediction intervals from a folder's seeds")
    p.add_argument("dir", type=Path, help="the suite's results folder, e.g. results/mismatch/standard")
    p.add_argument("--only", default="voila", help="algorithms to predict, e.g. voila (default)")
    p.add_argument("--out", type=Path, required=True, help="write OUT.csv and OUT.md")
    s = sub.add_parser("score", help="where a new seed landed against a prediction")
    s.add_argument("prediction", type=Path, help="a prediction.csv written by predict")
    s.add_argument("dir", type=Path, help="a folder holding the new seed (a copy of the suite's with --seeds N+1)")
    s.add_argument("--seed", type=int, required=True, help="the new seed")
    s.add_argument("--out", type=Path, required=True, help="write OUT.csv and OUT.md")
    args = parser.parse_args(argv)
    try:
        summary = read_summary(Layout(args.dir), say=lambda _line: None)
        if args.command == "predict":
            algorithms = [a.strip() for a in args.only.split(",") if a.strip()]
            table = predict(summary, algorithms)
            if table.empty:
                raise ValueError(f"predict: {args.dir} has no episodes of {', '.join(algorithms)}")
        else:
            if not args.prediction.is_file():
                raise ValueError(f"score: {args.prediction} not found; write it with `predict` first")
            table = score(pd.read_csv(args.prediction), summary, args.seed)
    except (StoreError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    _write(table, args.out, scored=args.command == "score")
    print(args.out.with_suffix(".md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
