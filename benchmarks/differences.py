"""A learner's Hausdorff distance minus its controls' and references', with seed-bootstrap intervals.

Every learned result is judged against its controls (``survival``, ``voila-shuffled``) and the untrained
references (``straight``, ``random``): this is that table, as data. Pure functions of a suite's
``summary.csv`` rows; the figure is :func:`benchmarks.figures.difference_forest`, the claims tool writes
both for the folders it reads (``python -m benchmarks.claims ... --out results/claims``), and the height
sweep's ``height_differences`` is this table per height.

A difference is mean(learner) - mean(other) over seeds [m] (negative: closer to the expert path), with the
95% interval of :func:`benchmarks.metrics.difference_interval` (both sides' seeds resampled); *better*
where the whole interval is below 0, *worse* where above, else *not distinguishable*. A control is the
one trained under the learner's condition; a reference has condition ``none``.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from benchmarks.metrics import difference_interval, seed_scores

BETTER, WORSE, NOT_DISTINGUISHABLE = "better", "worse", "not distinguishable"
DIFFERENCE_COLUMNS = ["where", "learner", "condition", "against", "diff_m", "ci_low_m", "ci_high_m", "n_seeds",
                      "verdict"]


def difference_verdict(low: float, high: float) -> str:
    """*better* when the interval [low, high] of learner - other is below 0, *worse* above, else neither
    (a NaN interval, e.g. one seed, is *not distinguishable*)."""
    return BETTER if high < 0 else WORSE if low > 0 else NOT_DISTINGUISHABLE


def learner_differences(summary: pd.DataFrame, learners: Sequence[str], comparisons: Sequence[str],
                        wheres: Sequence[str], seed: int = 0) -> pd.DataFrame:
    """One row per (where, learner, condition the learner was trained under, comparison present), in that
    order: :data:`DIFFERENCE_COLUMNS`.

    summary: episode rows (``algorithm, condition, world, split, seed, hausdorff_m``). wheres: split names
    (``train``, ``heldout``, ``deploy``) or world ids; a where selects the rows of that split or world.
    ``n_seeds`` is the smaller side's. Pairs with a missing side are left out."""
    out = []
    for where in wheres:
        rows = summary[(summary["split"] == where) | (summary["world"] == where)]
        groups = {key: seed_scores(frame) for key, frame in rows.groupby(["algorithm", "condition"], sort=True)}
        for learner in learners:
            for algorithm, condition in groups:
                if algorithm != learner:
                    continue
                for against in comparisons:
                    other = (against, condition) if (against, condition) in groups else (against, "none")
                    if other not in groups:
                        continue
                    a, b = groups[(learner, condition)], groups[other]
                    diff, low, high = difference_interval(a, b, seed=seed)
                    out.append({"where": where, "learner": learner, "condition": condition, "against": against,
                                "diff_m": diff, "ci_low_m": low, "ci_high_m": high,
                                "n_seeds": min(a.n_seeds, b.n_seeds), "verdict": difference_verdict(low, high)})
    return pd.DataFrame(out, columns=DIFFERENCE_COLUMNS)
