"""A learner's Hausdorff distance minus its controls' and references', with seed-bootstrap intervals.

Every learned result is judged against its controls (``survival``, ``voila-shuffled``) and the untrained
references (``straight``, ``random``): this is that table, as data. Pure functions of a suite's
``summary.csv`` rows; the figure is :func:`benchmarks.analysis.figures.difference_forest`, the claims tool writes
both for the folders it reads (``python -m benchmarks.analysis.claims ... --out results/claims``), and the height
sweep's ``height_differences`` is this table per height.

A difference is mean(learner) - mean(other) over seeds [m] (negative: closer to the expert path), with a
95% seed-bootstrap interval (:func:`benchmarks.analysis.metrics.compare`): paired by seed when both sides have the
same seeds (every entry of a suite does: seed s of each meets the same evaluation spawns and encoder, so
their difference is the unit of evidence), else the two sides' seeds resampled independently (widened to
Welch's t interval where that is wider, as the paired one is to the paired t); the unpaired interval and
its verdict are kept beside it. *better* where the whole interval is below 0, *worse* where
above, else *not distinguishable*, and *not distinguishable (underpowered)* when the observed difference is
also below the minimum detectable difference at 80% power (``mdd_m``, paired t-test on the per-seed
differences; ``seeds_needed``: the seeds the observed difference would need). A control is the one
trained under the learner's condition; a reference has condition ``none``.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from benchmarks.analysis.metrics import Difference, compare, seed_scores

BETTER, WORSE, NOT_DISTINGUISHABLE = "better", "worse", "not distinguishable"
UNDERPOWERED = "not distinguishable (underpowered)"
DIFFERENCE_COLUMNS = ["where", "learner", "condition", "against", "diff_m", "ci_low_m", "ci_high_m", "n_seeds",
                      "verdict", "paired", "unpaired_ci_low_m", "unpaired_ci_high_m", "unpaired_verdict", "mdd_m",
                      "seeds_needed"]
"""``ci_low_m, ci_high_m`` and ``verdict``: the paired interval where ``paired``, else the unpaired one."""


def difference_verdict(low: float, high: float) -> str:
    """*better* when the interval [low, high] of learner - other is below 0, *worse* above, else neither
    (a NaN interval, e.g. one seed, is *not distinguishable*)."""
    return BETTER if high < 0 else WORSE if low > 0 else NOT_DISTINGUISHABLE


def powered_verdict(difference: Difference) -> str:
    """:func:`difference_verdict` of the deciding interval, *underpowered* where it includes 0 and the
    observed difference is below the minimum detectable one."""
    verdict = difference_verdict(difference.low, difference.high)
    return UNDERPOWERED if verdict == NOT_DISTINGUISHABLE and difference.underpowered else verdict


def difference_row(difference: Difference) -> dict:
    """The statistics columns of :data:`DIFFERENCE_COLUMNS` for one comparison."""
    return {"diff_m": difference.diff, "ci_low_m": difference.low, "ci_high_m": difference.high,
            "n_seeds": difference.n_seeds, "verdict": powered_verdict(difference), "paired": difference.paired,
            "unpaired_ci_low_m": difference.unpaired_low, "unpaired_ci_high_m": difference.unpaired_high,
            "unpaired_verdict": difference_verdict(difference.unpaired_low, difference.unpaired_high),
            "mdd_m": difference.mdd, "seeds_needed": difference.seeds_needed}


def learner_differences(summary: pd.DataFrame, learners: Sequence[str], comparisons: Sequence[str],
                        wheres: Sequence[str], seed: int = 0, value: str = "hausdorff_m") -> pd.DataFrame:
    """One row per (where, learner, condition the learner was trained under, comparison present), in that
    order: :data:`DIFFERENCE_COLUMNS`.

    summary: episode rows (``algorithm, condition, world, split, seed`` and ``value``, Hausdorff by default;
    the ``_m`` columns are in ``value``'s units). wheres: split names (``train``, ``heldout``, ``deploy``) or
    world ids; a where selects the rows of that split or world. ``n_seeds``: the common seeds (paired) or
    the smaller side's. Pairs with a missing side are left out."""
    out = []
    for where in wheres:
        rows = summary[(summary["split"] == where) | (summary["world"] == where)]
        groups = {key: seed_scores(frame, value) for key, frame in rows.groupby(["algorithm", "condition"], sort=True)}
        for learner in learners:
            for algorithm, condition in groups:
                if algorithm != learner:
                    continue
                for against in comparisons:
                    other = (against, condition) if (against, condition) in groups else (against, "none")
                    if other not in groups:
                        continue
                    difference = compare(groups[(learner, condition)], groups[other], seed=seed)
                    out.append({"where": where, "learner": learner, "condition": condition, "against": against,
                                **difference_row(difference)})
    return pd.DataFrame(out, columns=DIFFERENCE_COLUMNS)
