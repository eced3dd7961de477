"""Per-cell numbers of the folders: Hausdorff to the expert path (train tracks 1-2, 10 common episodes each),
collisions, D's bank tau (selected round), and paired differences over seeds by the harness's own
statistics (``benchmarks.analysis.metrics.compare``: the paired bootstrap over seeds, the paired t interval,
and the envelope of the two that its verdicts use)."""
import json
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.analysis.metrics import compare, paired_seed_differences, seed_scores

rows = []
HERE = Path(__file__).resolve().parent
FOLDERS = ("aug", "base", "nd5", "mismatched")
for label, root in ((name, HERE / name) for name in FOLDERS):
    for cell in sorted(Path(root, "cells").glob("*__seed*")):
        if not (cell / "metrics.json").is_file():
            continue
        m = json.loads((cell / "metrics.json").read_text())
        meta = json.loads((cell / "meta.json").read_text())
        t = meta.get("trained_meta") or {}
        sel = t.get("reward_check_selected") or {}
        fin = t.get("reward_check_final") or {}
        first = (t.get("reward_checks") or [{}])[0]
        algo, cond, seed = cell.name.split("__")
        rows.append(dict(folder=label, algo=algo, seed=int(seed[4:]), h=m["hausdorff_m_mean"],
                         h01=m["hausdorff_m_by_world"]["voila/Road-01-v0"], h02=m["hausdorff_m_by_world"]["voila/Road-02-v0"],
                         coll=m["collision_rate"], tau_sel=sel.get("bank_tau"), tau_fin=fin.get("bank_tau"), tau_first=first.get("bank_tau"),
                         best_step=t.get("best_step"), train_s=meta.get("train_s")))
def f(x, d=2):
    return "" if x is None else (f"{x:.{d}f}" if isinstance(x, float) else str(x))
print("| folder | entry | seed | Hausdorff m (mean) | Road-01 | Road-02 | collisions | D tau first / selected / final round | selected step | train s |")
print("|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['folder']} | {r['algo']} | {r['seed']} | {f(r['h'],1)} | {f(r['h01'],1)} | {f(r['h02'],1)} | {f(r['coll'])} | "
          f"{f(r['tau_first'])} / {f(r['tau_sel'])} / {f(r['tau_fin'])} | {f(r['best_step'])} | {f(r['train_s'],0)} |")
by = {}
for r in rows:
    by.setdefault((r["folder"], r["algo"]), {})[r["seed"]] = r["h"]
print()
for k, v in sorted(by.items()):
    vals = [v[s] for s in sorted(v)]
    print(f"{k[0]:5s} {k[1]:10s} seeds {sorted(v)} mean {np.mean(vals):.1f} m  ({' / '.join(f'{x:.1f}' for x in vals)})")
SUMMARIES = {name: pd.read_csv(HERE / name / "summary.csv") for name in FOLDERS if (HERE / name / "summary.csv").is_file()}


def scores(folder: str, algorithm: str, condition: str):
    frame = SUMMARIES[folder]
    return seed_scores(frame[(frame["algorithm"] == algorithm) & (frame["condition"] == condition)])


def paired(a, b):
    """a, b: (folder, algorithm, condition); the seed-paired difference a - b of the mean Hausdorff [m]."""
    if a[0] not in SUMMARIES or b[0] not in SUMMARIES:
        return
    A, B = scores(*a), scores(*b)
    common = [s for s in A.seeds if s in set(B.seeds)]
    if not common:
        return
    d = compare(A, B)
    gaps = paired_seed_differences(A, B)  # per common seed, in A's order
    print(f"{'/'.join(a)} - {'/'.join(b)}: seeds {common}, differences {np.round(gaps, 1).tolist()}, paired mean {np.mean(gaps):.1f} m (difference of all seeds' means {d.diff:.1f}), "
          f"paired bootstrap [{d.paired_boot_low:.1f}, {d.paired_boot_high:.1f}], t [{d.paired_t_low:.1f}, {d.paired_t_high:.1f}], "
          f"verdict interval [{d.paired_low:.1f}, {d.paired_high:.1f}]"
          + (" (fewer than 5 seeds: too few for a verdict)" if len(common) < 5 else ""))


for a, b in [(("aug", "gaifo-sac", "matched"), ("aug", "survival", "matched")),
             (("aug", "gaifo-sac", "matched"), ("aug", "random", "none")),
             (("aug", "gaifo", "matched"), ("base", "gaifo", "matched")),
             (("aug", "gaifo-sac", "matched"), ("base", "gaifo-sac", "matched")),
             (("base", "gaifo-sac", "matched"), ("aug", "survival", "matched")),
             (("nd5", "gaifo-sac", "matched"), ("base", "gaifo-sac", "matched")),
             (("aug", "gaifo", "matched"), ("aug", "survival", "matched")),
             (("base", "gaifo", "matched"), ("aug", "survival", "matched")),
             (("mismatched", "gaifo-sac", "mismatched"), ("mismatched", "survival", "mismatched")),
             (("mismatched", "gaifo-sac", "mismatched"), ("base", "gaifo-sac", "matched")),
             (("mismatched", "gaifo", "mismatched"), ("mismatched", "survival", "mismatched"))]:
    paired(a, b)
