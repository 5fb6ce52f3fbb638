"""Can a participant's movement trials tell their own static trial from another participant's?
Measured on the shipped UE ADL data (issue 25, "Detection": the static trial's segment lengths
against the movement trials).

For every participant and arm, the static trial of each of the eight participants is used in
turn to calibrate that arm (:func:`~rhubm_qp.datasets.mocap.calibrate`, a left arm mirrored as
the pipeline reads it), and the arm's eight movement trials (every second frame, markers as
read) are fitted cluster by cluster to it. The own static trial gives 16 cases, the foreign ones
112. Statistics, each a median over frames and then over the arm's trials [mm]:

* ``hand RFB`` / ``hand RTHUM`` / ``hand RFTP``: the metacarpal, thumb and fingertip markers,
  present in every trial, fixed in the hand cluster by the static trial and carried into the
  movement frames by the cluster's fit, against where they are measured (the plate's placement
  on the hand, which differs between people while the plates are alike);
* ``elbow carried`` / ``wrist carried`` / ``GH carried``: a joint centre of the static trial
  (epicondyle midpoint, styloid midpoint, the tubercle prior) carried by the cluster on either
  side of the joint (upper arm and forearm, forearm and hand, acromion and upper arm): the
  distance between the two;
* ``GH SCoRE`` / ``elbow SCoRE`` / ``wrist SCoRE``: the functional centre (SCoRE between the two
  clusters, pooled over the arm's trials) against the static trial's landmark centre;
* ``upper arm length`` / ``forearm length``: the segment lengths between the functional centres
  (in the middle cluster) against the static trial's (GH prior to epicondyle midpoint,
  epicondyle to styloid midpoint): the static trial's segment lengths against the movement
  trials', as the issue asks;
* ``forearm plate`` / ``hand plate``: the clusters' rigid-fit RMS to the static shapes.

Printed: per statistic the own and foreign ranges and the gap (smallest foreign minus largest
own: a separating statistic has a positive gap), and a leave-one-participant-out check of the
threshold: chosen on the other seven participants' own arms (the largest of their 14 values,
so no own arm there is flagged), then applied to the held-out participant's two own arms (false
alarms) and to its 14 foreign cases (detections). Combinations (the sum of the logarithms of
each statistic over its median on the training own arms) are searched over all pairs, triples
and quadruples, so the best of them are chosen on all the data and flatter themselves.

Run: python benchmarks/static_trial_swap.py [DATA_DIR]   (about a minute)

Measured on the shipped data (no statistic separates, so no check is built; the static trial
is checked by its marker prefix, :mod:`rhubm_qp.datasets.ue_adl.participant`)::

    16 own arms, 112 foreign static trials swapped in; statistics in mm
    statistic                    own       foreign     gap   LOPO: own flagged, foreign detected
    hand RFB             1.8- 17.7     2.7- 50.7   -15.0   2/16 (ADL003 R, ADL003 L), 38/112 (34%)
    hand RTHUM           8.5- 34.0     8.3-108.4   -25.7   2/16 (ADL002 R, ADL002 L), 50/112 (45%)
    hand RFTP           10.4- 47.4    11.1-105.5   -36.3   1/16 (ADL003 L), 23/112 (21%)
    elbow carried        9.8- 29.4    10.6- 79.0   -18.8   1/16 (ADL001 L), 87/112 (78%)
    wrist carried       10.1- 34.0    11.1- 60.7   -22.9   1/16 (ADL006 L), 51/112 (46%)
    GH carried          17.8- 34.5    20.5-103.4   -14.0   1/16 (ADL001 L), 86/112 (77%)
    forearm plate        0.1-  1.4     0.1-  9.9    -1.3   1/16 (ADL007 R), 31/112 (28%)
    hand plate           0.3-  4.2     0.3-  4.1    -3.9   1/16 (ADL002 L), 7/112 (6%)
    GH SCoRE            49.4- 80.5    38.0-108.6   -42.5   1/16 (ADL005 L), 26/112 (23%)
    elbow SCoRE          7.6- 26.8     7.3- 79.2   -19.5   1/16 (ADL003 R), 61/112 (54%)
    wrist SCoRE          8.0- 34.2    11.4- 45.3   -22.8   1/16 (ADL006 L), 32/112 (29%)
    upper arm length     2.4- 34.5     0.5-108.0   -34.0   1/16 (ADL007 L), 48/112 (43%)
    forearm length       1.9- 24.7     0.6- 81.5   -24.1   2/16 (ADL002 R, ADL002 L), 54/112 (48%)

    the best of 1079 combinations (chosen on all the data: optimistic):
      hand RTHUM + elbow carried + GH carried + wrist SCoRE:
        own flagged 1/16 (ADL002 L), foreign 109/112 (97%), gap -1.33
      hand RFB + elbow carried + wrist carried + GH carried:
        own flagged 1/16 (ADL003 R), foreign 108/112 (96%), gap -0.61
      hand RFTP + elbow carried + GH carried + wrist SCoRE:
        own flagged 1/16 (ADL002 L), foreign 106/112 (95%), gap -0.78
      hand RTHUM + elbow carried + wrist SCoRE:
        own flagged 1/16 (ADL002 L), foreign 106/112 (95%), gap -1.07
      hand RTHUM + elbow carried + wrist carried + wrist SCoRE:
        own flagged 1/16 (ADL007 L), foreign 105/112 (94%), gap -0.81
      hand RTHUM + elbow carried + GH SCoRE + wrist SCoRE:
        own flagged 1/16 (ADL003 R), foreign 104/112 (93%), gap -1.04
      hand RFB + elbow carried + GH carried:
        own flagged 1/16 (ADL003 R), foreign 103/112 (92%), gap -0.81
      hand RTHUM + elbow carried + GH carried + elbow SCoRE:
        own flagged 1/16 (ADL002 L), foreign 102/112 (91%), gap -2.08
    combinations flagging no own arm by LOPO: 0; with a positive gap: 0
"""

from __future__ import annotations

import itertools
import sys
import warnings
from pathlib import Path

import numpy as np

from rhubm_qp.datasets.mocap import calibrate, cluster_fits, ue_adl_markerset
from rhubm_qp.datasets.mocap.calibration import static_positions
from rhubm_qp.datasets.mocap.joint_centres import score_centre
from rhubm_qp.datasets.ue_adl import read_trial
from rhubm_qp.exceptions import DataWarning

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
CLUSTERS = ("acromion", "humerus", "forearm", "hand")
STRIDE = 2


def _median_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.nanmedian(np.linalg.norm(a - b, axis=-1)))


def arm_statistics(cal, static_markers, trials) -> dict[str, float]:
    """The statistics [mm] (module docstring) of one arm's trials calibrated with ``cal``."""
    fits = [cluster_fits(pos, names, cal, CLUSTERS) for pos, names in trials]
    per_trial: dict[str, list[float]] = {}

    def add(name: str, value: float) -> None:
        per_trial.setdefault(name, []).append(value * 1e3)

    for (pos, names), fit in zip(trials, fits, strict=True):
        for marker, label in zip(static_markers, ("RFB", "RTHUM", "RFTP"), strict=True):
            measured = pos[:, names.index(marker)]
            add(
                f"hand {label}",
                _median_distance(measured, fit["hand"].apply(static_markers[marker])),
            )
        add(
            "elbow carried",
            _median_distance(fit["humerus"].apply(cal.elbow), fit["forearm"].apply(cal.elbow)),
        )
        add(
            "wrist carried",
            _median_distance(fit["forearm"].apply(cal.wrist), fit["hand"].apply(cal.wrist)),
        )
        add(
            "GH carried",
            _median_distance(
                fit["acromion"].apply(cal.gh_prior), fit["humerus"].apply(cal.gh_prior)
            ),
        )
        add(
            "forearm plate",
            float(np.nanmedian(np.where(fit["forearm"].valid, fit["forearm"].rms, np.nan))),
        )
        add("hand plate", float(np.nanmedian(np.where(fit["hand"].valid, fit["hand"].rms, np.nan))))
    out = {k: float(np.median(v)) for k, v in per_trial.items()}

    def score(a: str, b: str, prior: np.ndarray):
        cat = {
            (seg, what): np.concatenate([getattr(f[seg], what) for f in fits])
            for seg in (a, b)
            for what in ("rotation", "translation")
        }
        return score_centre(
            cat[(a, "rotation")],
            cat[(a, "translation")],
            cat[(b, "rotation")],
            cat[(b, "translation")],
            prior,
        )

    gh = score("acromion", "humerus", cal.gh_prior)
    elbow = score("humerus", "forearm", cal.elbow)
    wrist = score("forearm", "hand", cal.wrist)
    out["GH SCoRE"] = float(np.linalg.norm(gh.centre_b - cal.gh_prior)) * 1e3
    out["elbow SCoRE"] = float(np.linalg.norm(elbow.centre_a - cal.elbow)) * 1e3
    out["wrist SCoRE"] = float(np.linalg.norm(wrist.centre_a - cal.wrist)) * 1e3
    upper = np.linalg.norm(gh.centre_b - elbow.centre_a) - np.linalg.norm(cal.gh_prior - cal.elbow)
    fore = np.linalg.norm(elbow.centre_b - wrist.centre_a) - np.linalg.norm(cal.elbow - cal.wrist)
    out["upper arm length"] = abs(float(upper)) * 1e3
    out["forearm length"] = abs(float(fore)) * 1e3
    return out


def measure(root: Path) -> dict[tuple[str, str, str], dict[str, float]]:
    """(side, participant of the trials, participant of the static trial) -> statistics."""
    people = sorted(p.name for p in root.iterdir() if (p / f"{p.name}_static.csv.gz").is_file())
    out = {}
    for side in ("R", "L"):
        markerset = ue_adl_markerset(side)
        roles = [markerset.landmarks[r] for r in ("metacarpal", "thumb", "fingertip")]
        statics = {p: read_trial(root / p / f"{p}_static.csv.gz", side) for p in people}
        cals = {p: calibrate(statics[p], markerset) for p in people}
        markers = {p: static_positions(statics[p], roles) for p in people}
        for person in people:
            trials = []
            for path in sorted((root / person).glob(f"{person}?{side}?.csv.gz")):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", DataWarning)
                    trial = read_trial(path, side)
                trials.append((trial.positions[::STRIDE], list(trial.names)))
            for static in people:
                out[(side, person, static)] = arm_statistics(cals[static], markers[static], trials)
    return out


def lopo(values, combo: tuple[str, ...]) -> tuple[int, int, int, float, list[str]]:
    """(own arms flagged, foreign cases detected, foreign cases, all-data gap of the score,
    the own arms flagged)."""
    people = sorted({k[1] for k in values})
    own_keys = [k for k in values if k[1] == k[2]]
    flagged = detected = total = 0
    named = []
    for out in people:
        train = [values[k] for k in own_keys if k[1] != out]
        scale = {s: np.median([v[s] for v in train]) for s in combo}

        def score(v: dict[str, float], scale: dict[str, float] = scale) -> float:
            return sum(np.log(max(v[s], 1e-3) / scale[s]) for s in combo)

        threshold = max(score(v) for v in train)
        for k, v in values.items():
            if k[1] != out:
                continue
            if k[2] == out:
                flagged += score(v) > threshold
                named += [f"{k[1]} {k[0]}"] if score(v) > threshold else []
            else:
                detected += score(v) > threshold
                total += 1
    scale = {s: np.median([values[k][s] for k in own_keys]) for s in combo}
    scores = {k: sum(np.log(max(v[s], 1e-3) / scale[s]) for s in combo) for k, v in values.items()}
    gap = min(s for k, s in scores.items() if k[1] != k[2]) - max(scores[k] for k in own_keys)
    return int(flagged), int(detected), total, float(gap), named


def main(root: Path) -> None:
    values = measure(root)
    names = list(next(iter(values.values())))
    own = {s: [v[s] for k, v in values.items() if k[1] == k[2]] for s in names}
    foreign = {s: [v[s] for k, v in values.items() if k[1] != k[2]] for s in names}
    n_own, n_foreign = len(own[names[0]]), len(foreign[names[0]])
    print(f"{n_own} own arms, {n_foreign} foreign static trials swapped in; statistics in mm")
    head = f"{'statistic':18s} {'own':>13s} {'foreign':>13s} {'gap':>7s}"
    print(f"{head}   LOPO: own flagged, foreign detected")
    for s in names:
        f, d, t, _, who = lopo(values, (s,))
        lo, hi = min(foreign[s]), max(foreign[s])
        print(
            f"{s:18s} {min(own[s]):5.1f}-{max(own[s]):5.1f}   {lo:5.1f}-{hi:5.1f}"
            f" {lo - max(own[s]):+7.1f}   {f}/{n_own} ({', '.join(who)}), {d}/{t} ({d / t:.0%})"
        )
    combos = [c for r in (2, 3, 4) for c in itertools.combinations(names, r)]
    results = sorted(((lopo(values, c), c) for c in combos), key=lambda t: (-t[0][0], t[0][1]))
    print(f"\nthe best of {len(combos)} combinations (chosen on all the data: optimistic):")
    for (f, d, t, gap, who), c in results[::-1][:8]:
        print(f"  {' + '.join(c)}:")
        print(
            f"    own flagged {f}/{n_own} ({', '.join(who)}), foreign {d}/{t} ({d / t:.0%}), "
            f"gap {gap:+.2f}"
        )
    none = sum(1 for r, _ in results if r[0] == 0)
    positive = sum(1 for r, _ in results if r[3] > 0)
    print(f"combinations flagging no own arm by LOPO: {none}; with a positive gap: {positive}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT)
