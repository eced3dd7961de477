"""Per-condition numbers of a harness results folder: mean / per-seed Hausdorff, collided and parked shares,
the selected checkpoints' steps and each GAIfO cell's learning curve (from progress.csv).

    python results/gaifo-matched-quick/fixed-length/summarise.py _runs/fixed/mismatch/quick OUT_DIR

Parked = the episode ran to the time limit (200 steps on the road) with under 20 m progress along the route;
progress [m] = final x minus the track's route start x (the road tracks run along x).
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from envs.road.tracks import make_track

PARKED_PROGRESS_M = 20.0
TIME_LIMIT_STEPS = 200
CURVE_COLUMNS = ["time/total_timesteps", "returns/env_return", "gaifo/ep_len_mean", "gaifo/disc_acc_expert",
                 "gaifo/disc_acc_agent", "gaifo/reward_mean", "gaifo/absorbing_value", "gaifo/terminations",
                 "gaifo/absorbing_windows"]


def main(root: str, out: str) -> None:
    root_path, out_path = Path(root), Path(out)
    (out_path / "cells").mkdir(parents=True, exist_ok=True)
    frames, selections = [], []
    for cell in sorted((root_path / "runs").iterdir()):
        if not (cell / "manifest.json").exists():
            continue
        episodes = pd.read_csv(cell / "episodes.csv")
        with np.load(cell / "trajectories.npz", allow_pickle=False) as traj:
            final_x = [float(traj[key][-1, 0]) for key in episodes["trajectory_key"]]
        start_x = [make_track(int(w.split("-")[1])).start_x_m for w in episodes["world"]]
        episodes["progress_m"] = np.asarray(final_x) - np.asarray(start_x)
        episodes["parked"] = (episodes["length_steps"] >= TIME_LIMIT_STEPS) & (episodes["progress_m"] < PARKED_PROGRESS_M)
        frames.append(episodes)
        dest = out_path / "cells" / cell.name
        dest.mkdir(exist_ok=True)
        episodes.to_csv(dest / "episodes.csv", index=False)
        for name in ("selection.json", "logs/progress.csv"):
            for found in cell.glob(f"train/**/{name}"):
                shutil.copy(found, dest / Path(name).name)
        if (dest / "selection.json").exists():
            selections.append({"cell": cell.name, **json.loads((dest / "selection.json").read_text())})
    data = pd.concat(frames)
    data.to_csv(out_path / "episodes_all.csv", index=False)
    rows = []
    for (alg, cond), g in data.groupby(["algorithm", "condition"]):
        per_seed = g.groupby("seed")["hausdorff_m"].mean()
        rows.append({"algorithm": alg, "condition": cond, "seeds": len(per_seed), "episodes": len(g),
                     "hausdorff_m_mean": round(per_seed.mean(), 3),
                     "per_seed_m": " / ".join(f"{v:.1f}" for v in per_seed),
                     "collided_share": round(g["collided"].mean(), 3), "parked_share": round(g["parked"].mean(), 3),
                     "length_steps_mean": round(g["length_steps"].mean(), 1),
                     "progress_m_mean": round(g["progress_m"].mean(), 2)})
    summary = pd.DataFrame(rows)
    summary.to_csv(out_path / "summary.csv", index=False)
    print(summary.to_string(index=False))
    print(pd.DataFrame(selections).to_string(index=False))
    for dest in sorted((out_path / "cells").iterdir()):
        if (dest / "progress.csv").exists():
            curve = pd.read_csv(dest / "progress.csv")
            cols = [c for c in CURVE_COLUMNS if c in curve]
            print(dest.name)
            print(curve[cols].iloc[::4].round(3).to_string(index=False))


if __name__ == "__main__":
    main(*sys.argv[1:3])
