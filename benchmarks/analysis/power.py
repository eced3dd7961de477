"""Can a suite decide its questions? Its discriminative power per split, as data, and what would raise it.

Two checks per split (road: ``train``, ``heldout``; hallway: ``train``, ``deploy``), both on the per-seed
scores every verdict uses (a seed's mean over its episodes per world, then over the split's worlds):

- **oracle separation** (:func:`oracle_separation`): how far ``random`` lies from the ``oracle`` in units of
  the half-width of the oracle's 95% interval over seeds. A suite whose oracle is not clear of random
  cannot place any learner between the two (the default bar, :data:`MIN_SEPARATION`, is 5 half-widths).
- **control resolution** (:func:`control_resolution`): the half-width of a learner's paired interval
  against a control (the one its verdicts use, :func:`benchmarks.analysis.metrics.compare`). A learner whose
  effect over its controls is smaller than that cannot be shown to imitate.

Where a check falls short, the projection says what would meet it, measured from the same episodes: the
variance of the per-seed paired differences D_s is split into the evaluation episodes' part (within each
seed and world, the variance of the episode-paired differences over the episodes, divided by their number:
every entry meets the same spawns, so episode e of two entries is one pair) and the seeds' part (the rest:
training and encoder draw, which more episodes cannot remove). The t interval's half-width with n seeds
and k times the episodes is then t(0.975, n - 1) * sqrt((var_seed + var_episode / k) / n).

    from benchmarks.analysis.power import power_table
    power_table(read_summary(Layout(Path("results/mismatch/standard"))))
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import t

from benchmarks.analysis.metrics import compare, score_interval, seed_scores
from benchmarks.analysis.tables import to_markdown
from core.atomic import atomic_write_text

MIN_SEPARATION = 5.0
"""Fewest oracle half-widths between random and the oracle for a suite to place learners between them."""
CONTROL_HALF_WIDTH_BAR_M = {"road": 8.0, "hallway": 1.3}
"""Widest paired interval (half-width [m] of Hausdorff) against a control at which a domain's effects can be
decided. The road's effects over its controls are 10-25 m, decided at 8 m: about a tenth of the gap between random
and the SAC oracle on its training tracks (81 vs 3.8 m). The hallway's whole range is 16 m and its effects 0.2-2.5 m,
so the road's 8 m would pass any interval there; the same tenth of its gap (16.7 vs 3.8 m) is 1.3 m."""
MAX_CONTROL_HALF_WIDTH_M = CONTROL_HALF_WIDTH_BAR_M["road"]
"""The bar where the summary's domain is not known (worlds the registry does not hold: test stand-ins)."""
CONTROLS = ("survival", "survival-blind", "voila-shuffled")
"""Controls a learner is measured against where the summary holds them (the blind one: hallway only)."""
MAX_SEEDS = 1000
"""Projections stop here: beyond it the answer is "more seeds than any budget", reported as NaN."""


def t_half_width(variance: float, n_seeds: int) -> float:
    """Half-width of the 95% t interval of a mean of ``n_seeds`` values of variance ``variance``."""
    if n_seeds < 2 or not np.isfinite(variance):
        return float("nan")
    return float(t.ppf(0.975, n_seeds - 1) * np.sqrt(max(variance, 0.0) / n_seeds))


def seeds_for_half_width(variance: float, target: float, max_seeds: int = MAX_SEEDS) -> float:
    """Fewest seeds (>= 2) whose t half-width at ``variance`` is at most ``target``; NaN beyond ``max_seeds``."""
    if not np.isfinite(variance) or not np.isfinite(target) or target <= 0:
        return float("nan")
    for n in range(2, max_seeds + 1):
        if t_half_width(variance, n) <= target:
            return float(n)
    return float("nan")


def _rows(summary: pd.DataFrame, algorithm: str, condition: str, where: str) -> pd.DataFrame:
    rows = summary[(summary["algorithm"] == algorithm) & (summary["condition"] == condition)]
    return rows[(rows["split"] == where) | (rows["world"] == where)]


def variance_parts(a: pd.DataFrame, b: pd.DataFrame, value: str = "hausdorff_m") -> dict:
    """The per-seed paired differences of ``a`` minus ``b`` (episode rows with ``world, seed, episode`` and
    ``value``; episodes paired by (seed, world, episode)), and their variance split into episodes and seeds.

    Returns ``n_seeds``, ``n_episodes`` (per seed and world, the smallest), ``differences`` float [S] (each seed's
    mean over worlds of its mean episode difference), ``var_total`` (their sample variance), ``var_episode``
    (mean over seeds of the variance of D_s that its episodes alone contribute) and ``var_seed``
    (``var_total - var_episode``, floored at 0)."""
    keys = ["seed", "world", "episode"]
    pairs = a[keys + [value]].merge(b[keys + [value]], on=keys, suffixes=("_a", "_b"))
    pairs = pairs[np.isfinite(pairs[f"{value}_a"]) & np.isfinite(pairs[f"{value}_b"])]
    pairs = pairs.assign(gap=pairs[f"{value}_a"] - pairs[f"{value}_b"])
    cells = pairs.groupby(["seed", "world"])["gap"].agg(["mean", "var", "count"]).reset_index()
    per_seed = cells.groupby("seed")
    differences = per_seed["mean"].mean().to_numpy(np.float64)
    # var(D_s | seed) from its episodes: (1 / W^2) sum_w var_w / E_w
    episode_part = ((cells["var"] / cells["count"]).groupby(cells["seed"]).sum()
                    / per_seed.size() ** 2).to_numpy(np.float64)
    n = len(differences)
    var_total = float(np.var(differences, ddof=1)) if n >= 2 else float("nan")
    var_episode = float(np.mean(episode_part)) if n else float("nan")
    return {"n_seeds": n, "n_episodes": int(cells["count"].min()) if len(cells) else 0, "differences": differences,
            "var_total": var_total, "var_episode": var_episode,
            "var_seed": max(var_total - var_episode, 0.0) if n >= 2 else float("nan")}


ORACLES = ("oracle", "oracle-ppo")
"""The oracles a suite may hold: VOILA's SAC and GAIfO's PPO, each on the world's own progress reward."""


def oracle_separation(summary: pd.DataFrame, where: str, value: str = "hausdorff_m", seed: int = 0,
                      min_separation: float = MIN_SEPARATION, oracle_entry: str = "oracle") -> dict:
    """random minus ``oracle_entry`` on ``where`` in half-widths of the oracle's 95% interval over seeds (the
    percentile bootstrap of :func:`benchmarks.analysis.metrics.score_interval`, and never narrower than the t
    interval of its per-seed means), and the seeds the bar would need at the oracle's observed variance."""
    oracle, random = _rows(summary, oracle_entry, "none", where), _rows(summary, "random", "none", where)
    if oracle.empty or random.empty:
        return {}
    scores = seed_scores(oracle, value)
    mean, low, high = score_interval(scores, seed=seed)
    per_seed = scores.per_seed()  # [S] each seed's mean over the split's worlds
    var = float(np.var(per_seed, ddof=1)) if len(per_seed) >= 2 else float("nan")
    half = float(np.fmax((high - low) / 2, t_half_width(var, len(per_seed))))  # NaN with one seed
    gap = float(score_interval(seed_scores(random, value), seed=seed)[0] - mean)
    ratio = float("nan") if not np.isfinite(half) else gap / half if half > 0 else float("inf")
    check = "oracle separation" if oracle_entry == "oracle" else f"{oracle_entry} separation"
    return {"where": where, "check": check, "against": "random", "n_seeds": scores.n_seeds,
            "value_m": mean, "gap_m": gap, "half_width_m": half, "ratio": ratio,
            "meets": bool(gap >= min_separation * half), "bar": f">= {min_separation:g} half-widths",
            "seeds_needed": seeds_for_half_width(var, gap / min_separation)}


def control_resolution(summary: pd.DataFrame, learner: str, condition: str, control: str, where: str,
                       value: str = "hausdorff_m", seed: int = 0,
                       max_half_width_m: float = MAX_CONTROL_HALF_WIDTH_M) -> dict:
    """Half-width of ``learner`` minus ``control`` (paired over seeds, the interval verdicts use), and what it
    would take to bring it to ``max_half_width_m``: seeds at today's episodes, and the half-width today's
    seeds would reach with 4x and with unlimited episodes."""
    a, b = _rows(summary, learner, condition, where), _rows(summary, control, condition, where)
    if a.empty or b.empty:
        return {}
    d = compare(seed_scores(a, value), seed_scores(b, value), seed=seed)
    half = (d.high - d.low) / 2
    parts = variance_parts(a, b, value)
    n = parts["n_seeds"]
    return {"where": where, "check": f"{learner} ({condition}) - control", "against": control, "n_seeds": d.n_seeds,
            "value_m": d.diff, "gap_m": float("nan"), "half_width_m": half, "ratio": float("nan"),
            "meets": bool(half <= max_half_width_m), "bar": f"half-width <= {max_half_width_m:g} m",
            "seeds_needed": seeds_for_half_width(parts["var_total"], max_half_width_m),
            "n_episodes": parts["n_episodes"], "sd_seed_m": float(np.sqrt(parts["var_seed"])),
            "sd_episode_m": float(np.sqrt(parts["var_episode"])),
            "half_width_4x_episodes_m": t_half_width(parts["var_seed"] + parts["var_episode"] / 4, n),
            "half_width_no_episode_noise_m": t_half_width(parts["var_seed"], n),
            "seeds_needed_4x_episodes": seeds_for_half_width(parts["var_seed"] + parts["var_episode"] / 4,
                                                             max_half_width_m)}


def control_bar_m(summary: pd.DataFrame) -> float:
    """:data:`CONTROL_HALF_WIDTH_BAR_M` of the summary's domain (its first world the registry knows), else
    :data:`MAX_CONTROL_HALF_WIDTH_M`."""
    from envs.registry import UnknownWorldError, get_world

    for world in dict.fromkeys(summary["world"]):
        try:
            return CONTROL_HALF_WIDTH_BAR_M.get(get_world(world).domain, MAX_CONTROL_HALF_WIDTH_M)
        except UnknownWorldError:
            continue
    return MAX_CONTROL_HALF_WIDTH_M


POWER_COLUMNS = ["where", "check", "against", "n_seeds", "value_m", "gap_m", "half_width_m", "ratio", "meets",
                 "bar", "seeds_needed", "n_episodes", "sd_seed_m", "sd_episode_m", "half_width_4x_episodes_m",
                 "half_width_no_episode_noise_m", "seeds_needed_4x_episodes"]


def power_table(summary: pd.DataFrame, learners: Sequence[str] = ("voila",), controls: Sequence[str] = CONTROLS,
                value: str = "hausdorff_m", seed: int = 0) -> pd.DataFrame:
    """One row per split for each oracle's separation (:data:`ORACLES` the summary holds), then one per
    (split, learner, condition, control) it holds: :data:`POWER_COLUMNS` (NaN where a column does not apply).
    The control rows' bar is the domain's (:func:`control_bar_m`)."""
    splits = [s for s in ("train", "heldout", "deploy") if s in set(summary["split"])]
    bar_m = control_bar_m(summary)
    rows = []
    for where in splits:
        rows += [oracle_separation(summary, where, value, seed, oracle_entry=o) for o in ORACLES]
        for learner in learners:
            conditions = sorted(set(summary.loc[summary["algorithm"] == learner, "condition"]))
            for condition in conditions:
                rows += [control_resolution(summary, learner, condition, control, where, value, seed, bar_m)
                         for control in controls]
    return pd.DataFrame([r for r in rows if r], columns=POWER_COLUMNS)


def power_markdown(table: pd.DataFrame) -> str:
    """The table as markdown with a header that says how to read it."""
    header = ("Can this suite decide? `oracle separation`: random minus oracle (`gap_m`) in half-widths of the "
              "oracle's 95% interval over seeds (`ratio`); `learner - control`: the learner's paired difference "
              "(`value_m`) and the half-width of its 95% interval (the envelope of the paired bootstrap and t "
              "interval that verdicts use). `seeds_needed`: seeds that would meet the bar at the observed "
              "variance and today's episodes; `sd_seed_m` / `sd_episode_m`: the per-seed difference's spread "
              "from training and encoder draws vs from the evaluation episodes; `half_width_4x_episodes_m`, "
              "`half_width_no_episode_noise_m`: today's seeds with 4x / unlimited episodes per world "
              "(t interval). Hausdorff [m], lower is better.\n\n")
    shown = table.copy()
    for column in shown.columns:
        if shown[column].dtype.kind == "f":
            shown[column] = shown[column].map(lambda x: "" if pd.isna(x) else f"{x:.2f}")
    return header + to_markdown(shown)


def write_power(table: pd.DataFrame, stem: Path) -> list[Path]:
    """``STEM.csv`` and ``STEM.md`` (:func:`power_markdown`) of a power table."""
    paths = [stem.with_suffix(".csv"), stem.with_suffix(".md")]
    atomic_write_text(paths[0], table.to_csv(index=False))
    atomic_write_text(paths[1], power_markdown(table))
    return paths
