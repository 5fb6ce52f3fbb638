"""How the position-only orientation's neighbours and smoothing were chosen (issue 23).

Nested leave-one-participant-out on the shipped UE ADL people: each outer fold holds one person
out (trial 1 of each task and arm scored); on the other seven, a grid of settings (neighbours of
the same task or of every task, their number, the smoothing) is scored by inner
leave-one-participant-out, the best is kept and scored on the held-out person. The estimate is
:func:`rhubm_qp.prior.orientation.lookup_orientation`'s (the chordal mean of the nearest frames
by palm position relative to the upright shoulder over the arm length, smoothed over time), on
every 16th reliable frame of the training trials as the lookup table stores them, each person by
their own calibrated model. The score is the RMS geodesic angle [deg] between the estimated and
the measured hand orientation over the reliable frames, per trial, averaged.

Usage: ``python benchmarks/orientation_nested_cv.py [--grid task,k,smooth;...]`` (about two
minutes on two cores, after the trials are in the measured-trial cache).
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "ue_adl"
TASKS = ("reach_across", "comb_hair", "drink", "forward_reach")
STRIDE = 16


def trials(data: Path) -> list[dict]:
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import load_trial, resolve_cache

    ds = open_dataset(data)
    out = []
    for p in sorted(ds.participants):
        for side in ("R", "L"):
            for task in TASKS:
                for n in (1, 2):
                    tr = load_trial(ds, p, task, n, side, resolve_cache(None))
                    valid = ~np.asarray(tr.flags, bool)
                    st = int(np.argmax(valid))
                    m = tr.model
                    s0 = m.landmarks(np.zeros(10))["shoulder"]
                    arm = m.subject.upper_arm + m.subject.forearm
                    h = tr.hand[st:]
                    out.append(
                        {
                            "p": p,
                            "task": task,
                            "n": n,
                            "rel": (h[:, :3, 3] - s0) / arm,
                            "rot": h[:, :3, :3],
                            "valid": valid[st:],
                            "t": np.asarray(tr.time)[st:],
                        }
                    )
    return out


def score(train: list[dict], test: list[dict], same_task: bool, k: int, smooth: float) -> float:
    from scipy.ndimage import gaussian_filter1d
    from scipy.spatial import cKDTree

    from rhubm_qp.prediction.hand_input import angle_between
    from rhubm_qp.prior.orientation import nearest_rotation

    out = []
    for r in test:
        tr = [x for x in train if not same_task or x["task"] == r["task"]]
        f = np.vstack([x["rel"][np.nonzero(x["valid"])[0][::STRIDE]] for x in tr])
        rot = np.vstack([x["rot"][np.nonzero(x["valid"])[0][::STRIDE]] for x in tr])
        _, idx = cKDTree(f).query(r["rel"], k=k)
        step = float(np.median(np.diff(r["t"])))
        mean = gaussian_filter1d(rot[idx].mean(axis=1), smooth / step, axis=0, mode="nearest")
        e = np.rad2deg(angle_between(nearest_rotation(mean), r["rot"]))[r["valid"]]
        out.append(np.sqrt(np.mean(e**2)))
    return float(np.mean(out))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=str(DATA))
    args = ap.parse_args()
    rows = trials(Path(args.data))
    people = sorted({r["p"] for r in rows})
    grid = [(0, 15, 0.1), (0, 40, 0.1), (0, 80, 0.2)]
    grid += list(itertools.product((1,), (5, 15, 40, 80, 160), (0.05, 0.1, 0.2, 0.3)))
    held, first = [], []
    for pid in people:
        inner = [p for p in people if p != pid]
        best = min(
            grid,
            key=lambda g: np.mean(
                [
                    score(
                        [r for r in rows if r["p"] not in (pid, q)],
                        [r for r in rows if r["p"] == q and r["n"] == 1],
                        *g,
                    )
                    for q in inner
                ]
            ),
        )
        train = [r for r in rows if r["p"] != pid]
        test = [r for r in rows if r["p"] == pid and r["n"] == 1]
        held.append(score(train, test, *best))
        first.append(score(train, test, 0, 15, 0.1))
        print(
            f"{pid}: chosen same_task={best[0]} k={best[1]} smoothing={best[2]} s; held out "
            f"{held[-1]:.2f} deg (the first version, every task, 15, 0.1 s: {first[-1]:.2f})",
            flush=True,
        )
    print(
        f"mean over the held-out people: {np.mean(held):.2f} deg (first version "
        f"{np.mean(first):.2f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
