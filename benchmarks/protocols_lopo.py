"""The three protocols of ``crossval --protocol`` on the shipped people (issue 23, item 3).

``rhubm-qp crossval DATA --protocol measured,cold,position-only`` fits a prior per fold first
(minutes per fold). This script runs the same :func:`rhubm_qp.evaluate.crossval.crossval` with
fold priors fitted before (``--folds DIR`` holding ``<n>_<participant>/prior.npz``, as
``crossval --learn prior`` writes under ``OUT/folds`` or ``benchmarks/predict_lopo.py --fit``
under its ``--folds``), so that only the tracking runs: ``qp_human`` with the fold's prior under
each protocol, both arms, every trial. It prints the mean 7-arm-joint RMS [deg] per protocol,
arm and task over the held-out people, with the converged share, and writes the rows to
``--out`` (the ``rms.csv`` columns plus ``fold``).

Usage: ``python benchmarks/protocols_lopo.py --folds CV/folds --out P.csv [--jobs 2]
[--methods qp_human] [--summary]`` (``CV`` the report folder of a ``crossval --learn prior``
run).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "ue_adl"
TASKS = ("reach_across", "comb_hair", "drink", "forward_reach")
PROTOCOLS = ("measured", "cold", "position-only")
ARM_JOINTS = 7


def table(path: Path) -> str:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    arm: dict[tuple[str, str, str, str, str, str], list[float]] = {}
    for r in rows:
        if r["included"] != "1" or r["joint"] in ("torso_flexion", "torso_lateral_flexion"):
            continue
        if r["joint"] == "torso_rotation":
            continue
        key = (r["method"], r["side"], r["task"], r["participant"], r["trial"], r["fold"])
        arm.setdefault(key, []).append(float(r["rms_deg"]))
    per = {k: float(np.mean(v)) for k, v in arm.items() if len(v) == ARM_JOINTS}
    methods = sorted({k[0] for k in per}, key=lambda m: (m.split("@")[0], m.count("@"), m))
    lines = ["| method | arm | " + " | ".join(TASKS) + " |", "|" + "---|" * (len(TASKS) + 2)]
    for m in methods:
        for side in ("R", "L"):
            cells = []
            for task in TASKS:
                v = [x for k, x in per.items() if k[0] == m and k[1] == side and k[2] == task]
                cells.append(f"{np.mean(v):.1f}" if v else "")
            lines.append(f"| {m} | {side} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    from rhubm_qp.evaluate.crossval import crossval
    from rhubm_qp.evaluate.priors import with_prior

    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--folds", help="the fold priors: <n>_<participant>/prior.npz (not with --summary)"
    )
    ap.add_argument("--out", required=True)
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--methods", default="qp_human")
    ap.add_argument("--protocols", default=",".join(PROTOCOLS))
    ap.add_argument("--participants", default=None)
    ap.add_argument("--summary", action="store_true", help="print the table of --out only")
    args = ap.parse_args()
    out = Path(args.out)
    if args.summary:
        print(table(out))
        return 0
    if args.folds is None:
        ap.error("--folds DIR is needed to track (the OUT/folds of crossval --learn prior)")
    folds = {p.name.split("_", 1)[1]: p / "prior.npz" for p in Path(args.folds).iterdir()}

    def train(fold):
        return with_prior(args.methods, folds[fold.held_out])

    people = None if args.participants is None else args.participants.split(",")
    result = crossval(
        args.data, train, participants=people, protocol=args.protocols, jobs=args.jobs
    )
    rows = result.rms_rows()
    converged = {}
    for o in result.evaluation.outcomes:
        for m in o.methods if o.ok else ():
            converged.setdefault(m.label, []).append(float(np.mean(m.converged[~o.measured_flags])))
    with out.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(table(out))
    for label, v in converged.items():
        print(
            f"{label}: converged {100 * np.mean(v):.2f} % of reliable frames (worst trial "
            f"{100 * min(v):.1f} %)"
        )
    print(f"tracking {result.evaluation.seconds:.0f} s, {len(result.evaluation.failed)} failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
