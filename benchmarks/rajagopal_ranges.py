"""Frames of the shipped data outside the Rajagopal 2016 ranges (a count, not a timing).

Per coordinate, over every right-arm trial of DATA_DIR: the measured angles and each method's,
written on the Z-X-Y principal branch (``to_opensim_array(q, in_range=False)``, the export
before issue 15) and with the in-range rewriting (the default, what the report writes). Also
the humerus orientation OpenSim shows after clamping, against the true one.

Run: python benchmarks/rajagopal_ranges.py [DATA_DIR] [--methods ln,wln_cwm,qp_cwm] [--jobs 2]
     python benchmarks/rajagopal_ranges.py --random 20000   (uniform postures in our limits)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rhubm_qp.body import conventions
from rhubm_qp.body.conventions import OPENSIM_NAMES, to_opensim_array
from rhubm_qp.body.rajagopal import RAJAGOPAL_LOCKED, RAJAGOPAL_RANGES
from rhubm_qp.evaluate import evaluate

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
LO = np.array([RAJAGOPAL_RANGES[n][0] for n in OPENSIM_NAMES])
HI = np.array([RAJAGOPAL_RANGES[n][1] for n in OPENSIM_NAMES])


def clamped_humerus_error_deg(angles: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Angle [deg] between the humerus OpenSim shows (coordinates clamped) and the true one."""
    c = np.clip(angles, LO, HI)
    shown = conventions._rz(c[:, 3]) @ conventions._rx(c[:, 4]) @ conventions._ry(c[:, 5])
    true = conventions.humerus_rotation_matrix(q)
    cos = (np.einsum("nij,nij->n", shown, true) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def random_postures(n: int) -> None:
    """Share of postures drawn uniformly inside the Table 3.8 limits that leave each range."""
    import rhubm_qp

    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.80, mass=86.0))
    q = np.random.default_rng(0).uniform(model.lower, model.upper, size=(n, 10))
    print(f"{n} postures uniform in the Table 3.8 limits: share outside the Rajagopal ranges")
    for label, in_range in (("principal branch", False), ("in-range rewriting", True)):
        a = to_opensim_array(q, in_range=in_range)
        out = (a < LO - 1e-9) | (a > HI + 1e-9)
        shares = " ".join(f"{n}:{100 * out[:, j].mean():.0f}%" for j, n in enumerate(OPENSIM_NAMES))
        err = clamped_humerus_error_deg(a, q)
        print(f"  {label}: {shares}")
        print(
            f"    any arm_* outside {100 * out[:, 3:6].any(axis=1).mean():.1f}%; humerus shown "
            f"after clamping: median {np.median(err):.1f}, p90 {np.percentile(err, 90):.1f}, "
            f"max {err.max():.1f} deg off"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data_dir", nargs="?", default=str(DEFAULT))
    parser.add_argument("--methods", default="ln,wln_cwm,qp_cwm")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--random", type=int, help="N random postures instead of the data")
    args = parser.parse_args()
    if args.random:
        random_postures(args.random)
        return
    evaluation = evaluate(args.data_dir, args.methods, jobs=args.jobs)
    series: dict[str, list[np.ndarray]] = {"measured": []}
    for o in evaluation.outcomes:
        if not o.ok:
            continue
        for label, q in [("measured", o.q_measured)] + [(m.label, m.q) for m in o.methods]:
            series.setdefault(label, []).append(q[np.all(np.isfinite(q), axis=1)])
    ok = sum(o.ok for o in evaluation.outcomes)
    print(f"{ok} trials of {args.data_dir}; frames outside the Rajagopal2016.osim ranges")
    print("(principal Z-X-Y branch -> in-range rewriting):\n")
    print("| coordinate | range [deg] | " + " | ".join(series) + " |")
    print("|---|---|" + "---|" * len(series))
    outside = {}
    for label, qs in series.items():
        q = np.concatenate(qs)
        before, after = to_opensim_array(q, in_range=False), to_opensim_array(q)
        outside[label] = (
            q.shape[0],
            ((before < LO - 1e-9) | (before > HI + 1e-9)).sum(axis=0),
            ((after < LO - 1e-9) | (after > HI + 1e-9)).sum(axis=0),
            clamped_humerus_error_deg(before, q),
            clamped_humerus_error_deg(after, q),
        )
    for j, name in enumerate(OPENSIM_NAMES):
        lo, hi = np.degrees([LO[j], HI[j]])
        cells = [f"{b[j]} -> {a[j]} / {n}" for n, b, a, _, _ in outside.values()]
        locked = " (locked)" if name in RAJAGOPAL_LOCKED else ""
        print(f"| {name}{locked} | {lo:.0f}..{hi:.0f} | " + " | ".join(cells) + " |")
    print("\nHumerus orientation shown after OpenSim's clamping vs the true one [deg]:")
    for label, (n, _, _, e_before, e_after) in outside.items():
        print(
            f"  {label:10s} frames > 5 deg off {np.sum(e_before > 5)} -> {np.sum(e_after > 5)} "
            f"of {n}; mean {e_before.mean():5.2f} -> {e_after.mean():5.2f}; "
            f"max {e_before.max():6.2f} -> {e_after.max():6.2f}"
        )


if __name__ == "__main__":
    main()
