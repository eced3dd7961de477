"""Per-cell numbers of the two folders: Hausdorff to the expert path (train tracks 1-2, 10 common episodes each),
collisions, D's bank tau (selected round), paired differences over seeds."""
import json
from pathlib import Path

import numpy as np

rows = []
HERE = Path(__file__).resolve().parent
for label, root in (("aug", HERE / "aug"), ("base", HERE / "base"), ("nd5", HERE / "nd5")):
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
def paired(a, b):
    A, B = by.get(a, {}), by.get(b, {})
    common = sorted(set(A) & set(B))
    if not common:
        return
    d = np.array([A[s] - B[s] for s in common])
    rng = np.random.default_rng(0)
    boots = [rng.choice(d, len(d)).mean() for _ in range(10000)]
    lo, hi = np.percentile(boots, [2.5, 97.5])
    print(f"{a} - {b}: seeds {common}, differences {np.round(d,1).tolist()}, mean {d.mean():.1f} m, bootstrap 95% [{lo:.1f}, {hi:.1f}]"
          + (" (fewer than 5 seeds: too few for a verdict)" if len(common) < 5 else ""))
for a, b in [(("aug","gaifo-sac"),("aug","survival")), (("aug","gaifo-sac"),("aug","random")), (("aug","gaifo"),("base","gaifo")),
             (("aug","gaifo-sac"),("base","gaifo-sac")),
             (("base","gaifo-sac"),("aug","survival")), (("nd5","gaifo-sac"),("base","gaifo-sac")), (("aug","gaifo"),("aug","survival")), (("base","gaifo"),("aug","survival"))]:
    paired(a, b)
