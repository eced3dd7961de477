"""A decision fixed before its cells ran, read from a results folder: one learner against each comparison,
paired over the seeds both ran, per split, with the robustness the rule asks for.

"Decided" (:attr:`benchmarks.analysis.metrics.Difference.robust`): the paired 95% interval of the mean difference
(the envelope of the paired bootstrap and the paired t interval, as every verdict in ``claims.md``) excludes 0,
and the median of the per-seed differences and the mean with any one seed left out keep its sign. Otherwise
undecided, with the minimum detectable difference at the seeds there are (80% power, paired t, alpha 0.05).

    python -m benchmarks.analysis.decide results/mismatch/standard --learner voila:mismatched \\
        --against survival:mismatched,voila-shuffled:mismatched,oracle:none \\
        --out results/mismatch/standard/decision-q1-result
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.analysis.borrow import with_borrowed
from benchmarks.analysis.metrics import compare, paired_seed_differences, seed_scores
from benchmarks.analysis.tables import read_summary, to_markdown
from benchmarks.experiment.store import Layout, StoreError
from core.atomic import atomic_write_text

DECISION_COLUMNS = ["learner", "against", "split", "n_seeds", "seeds", "per_seed_diff_m", "diff_m", "ci_low_m",
                    "ci_high_m", "median_diff_m", "leave_one_out_low_m", "leave_one_out_high_m", "mdd_m",
                    "decision"]
LEARNER_BETTER, AGAINST_BETTER, UNDECIDED = "learner better", "comparison better", "undecided"


def _group(summary: pd.DataFrame, spec: str, split: str) -> pd.DataFrame:
    algorithm, _, condition = spec.partition(":")
    return summary[(summary["algorithm"] == algorithm) & (summary["condition"] == (condition or "none"))
                   & (summary["split"] == split)]


def decide(summary: pd.DataFrame, learner: str, against: Sequence[str], splits: Sequence[str],
           seed: int = 0) -> pd.DataFrame:
    """:data:`DECISION_COLUMNS`, one row per (comparison, split); a side with no episodes there is a ValueError
    naming it. ``learner`` and ``against``: ``ALGO:CONDITION`` (``ALGO`` alone: condition ``none``)."""
    rows = []
    for other in against:
        for split in splits:
            a, b = _group(summary, learner, split), _group(summary, other, split)
            for spec, frame in ((learner, a), (other, b)):
                if frame.empty:
                    raise ValueError(f"decide: {spec} has no episodes on the {split} split of this folder")
            common = sorted(set(a["seed"]) & set(b["seed"]))  # paired: the seeds both sides ran
            if len(common) < 2:
                raise ValueError(f"decide: {learner} and {other} share {len(common)} seed(s) on {split}; the rule "
                                 "pairs at least two")
            sa, sb = seed_scores(a[a["seed"].isin(common)]), seed_scores(b[b["seed"].isin(common)])
            d = compare(sa, sb, seed=seed)
            gaps = paired_seed_differences(sa, sb)
            decision = (UNDECIDED if not d.robust else LEARNER_BETTER if d.high < 0 else AGAINST_BETTER)
            rows.append({"learner": learner, "against": other, "split": split, "n_seeds": d.n_seeds,
                         "seeds": " ".join(map(str, sa.seeds)), "per_seed_diff_m": " ".join(f"{g:.6g}" for g in gaps),
                         "diff_m": d.diff, "ci_low_m": d.low, "ci_high_m": d.high, "median_diff_m": d.median_gap,
                         "leave_one_out_low_m": d.leave_one_out_low, "leave_one_out_high_m": d.leave_one_out_high,
                         "mdd_m": d.mdd, "decision": decision})
    return pd.DataFrame(rows, columns=DECISION_COLUMNS)


def decision_markdown(table: pd.DataFrame) -> str:
    shown = pd.DataFrame({
        "learner - against": table["learner"] + " - " + table["against"], "split": table["split"],
        "seeds": table["n_seeds"],
        "mean [95% paired interval] [m]": [f"{m:+.1f} [{lo:+.1f}, {hi:+.1f}]" for m, lo, hi in
                                           zip(table["diff_m"], table["ci_low_m"], table["ci_high_m"], strict=True)],
        "median [m]": table["median_diff_m"].map(lambda v: f"{v:+.1f}"),
        "leave one out [m]": [f"[{lo:+.1f}, {hi:+.1f}]" for lo, hi in
                              zip(table["leave_one_out_low_m"], table["leave_one_out_high_m"], strict=True)],
        "MDD at these seeds [m]": table["mdd_m"].map(lambda v: f"{v:.1f}" if np.isfinite(v) else ""),
        "decision": [f"**{d}**" if d != UNDECIDED else d for d in table["decision"]]})
    per_seed = pd.DataFrame({"learner - against": table["learner"] + " - " + table["against"],
                             "split": table["split"], "seeds": table["seeds"],
                             "per seed [m]": [", ".join(f"{float(v):+.1f}" for v in str(s).split())
                                              for s in table["per_seed_diff_m"]]})
    return ("Decided: the paired 95% interval excludes 0 and the median and every leave-one-out mean keep its "
            "sign (`benchmarks.analysis.decide`). Negative: the learner is closer to the expert path.\n\n"
            + to_markdown(shown) + "\nPer-seed differences:\n\n" + to_markdown(per_seed))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.analysis.decide",
                                     description="A learner against comparisons, paired over seeds, with the "
                                                 "decision rule (interval, median, leave-one-out).")
    parser.add_argument("dir", type=Path, help="a results folder, e.g. results/mismatch/standard")
    parser.add_argument("--learner", required=True, help="ALGO:CONDITION, e.g. voila:mismatched")
    parser.add_argument("--against", required=True, help="ALGO:CONDITION,..., e.g. survival:mismatched,oracle:none")
    parser.add_argument("--splits", default="train,heldout", help="splits to decide on (default train,heldout)")
    parser.add_argument("--out", type=Path, required=True, help="write OUT.csv and OUT.md")
    args = parser.parse_args(argv)
    try:
        layout = Layout(args.dir)
        summary, _ = with_borrowed(layout, read_summary(layout, say=lambda _line: None))
        table = decide(summary, args.learner, [a.strip() for a in args.against.split(",") if a.strip()],
                       [s.strip() for s in args.splits.split(",") if s.strip()])
    except (StoreError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    atomic_write_text(args.out.with_suffix(".csv"), table.to_csv(index=False))
    atomic_write_text(args.out.with_suffix(".md"), decision_markdown(table))
    print(args.out.with_suffix(".md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
