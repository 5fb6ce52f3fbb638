"""Cold-start accuracy of ``rhubm_qp.predict`` by leave-one-participant-out (issue 23, item 2).

For each shipped UE ADL participant (the held-out one), the fold's prior is fitted on the other
seven (both arms, :func:`rhubm_qp.prior.fit.fit_human_prior`, the settings of ``rhubm-qp
crossval --learn prior``) and cached under ``--folds`` (fitting takes minutes; a fold whose
``prior.npz`` exists is reused). Then trial 1 of each task and arm of the held-out person is
predicted under several protocols, and the mean 7-arm-joint RMS [deg] against the measured
angles (reliable frames, from the first reliable one, as ``evaluate`` scores) is written per
trial to ``--out`` (CSV) and summarised per protocol, task and arm:

=============  ==================================================================================
protocol       model and start
=============  ==================================================================================
A              evaluate's: the marker-calibrated model, the measured start posture
L5             ``predict`` with all five calibrated lengths given, start from the prior
L5_pos         L5 without the hand orientation (position-only)
C              ``predict`` with height and mass only, Winter's stature ratios (the issue's C)
C_pos          C without the hand orientation
R              ``predict`` with height and mass only, its default: the lengths from ratios of
               height learned on the fold's training people (their static-trial lengths, mean
               ratio per length; :func:`rhubm_qp.body.stature.learned_ratios`)
R_pos          R without the hand orientation (its default: the orientation estimated from the
               fold prior's lookup table)
L5_pos1        L5_pos with the measured orientation of the first frame given
               (``start_orientation``: one known hand orientation, a resting pose)
R_pos1         R_pos likewise
=============  ==================================================================================

Usage: ``python benchmarks/predict_lopo.py --out lopo.csv --folds FOLDS [--fit]
[--participants ADL001,...]
[--protocols A,C,...]`` (``--fit`` fits the missing fold priors; without it only the
participants whose fold prior is cached are predicted; one process: run two with disjoint
``--participants`` on two cores).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "ue_adl"
TASKS = ("reach_across", "comb_hair", "drink", "forward_reach")
PROTOCOLS = ("A", "L5", "L5_pos", "L5_pos1", "C", "C_pos", "R", "R_pos", "R_pos1")


def fold_priors(folder: Path, data: Path, fit: bool) -> dict[str, Path]:
    """participant -> the fold prior trained without them (fitted when missing and ``fit``;
    else left out)."""
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate.crossval import lopo_folds

    parts = sorted(open_dataset(data).participants)
    out = {}
    trials = None
    for fold in lopo_folds(parts):
        path = folder / f"{fold.number}_{fold.held_out}" / "prior.npz"
        if not path.exists() and not fit:
            continue
        if not path.exists():
            from rhubm_qp.evaluate.training_data import collect_training_trials
            from rhubm_qp.prior.fit import FitSettings, fit_human_prior

            if trials is None:
                trials, _ = collect_training_trials(data, jobs=1)
            mine = [t for t in trials if t.participant in set(fold.training)]
            prior = fit_human_prior(mine, FitSettings(), command=f"without {fold.held_out}")
            path.parent.mkdir(parents=True, exist_ok=True)
            prior.save(path)
        out[fold.held_out] = path
    return out


def load(dataset, pid, task, side):
    from rhubm_qp.datasets.trial_cache import load_trial, resolve_cache

    return load_trial(dataset, pid, task, 1, side, resolve_cache(None))


def fold_ratios(subjects: dict[str, list], training: list[str]) -> dict[str, float]:
    """Mean length / height of the training people (both arms) per field."""
    from rhubm_qp.body.stature import learned_ratios

    return learned_ratios(s for p in training for s in subjects[p])


def arm_rms(q_pred, q_meas, valid):
    d = q_pred[valid] - q_meas[valid]
    return float(np.rad2deg(np.sqrt(np.mean(d**2, axis=0)))[3:].mean())


def summarise(path: Path) -> str:
    """The table of a study CSV: mean over the held-out people per protocol, arm and task."""
    with path.open() as f:
        rows = list(csv.DictReader(f))
    people = sorted({r["participant"] for r in rows})
    lines = [f"{len(people)} held-out people: {', '.join(people)}", ""]
    head = "| protocol | arm | " + " | ".join(TASKS) + " | converged | over speed | outside |"
    lines += [head, "|" + "---|" * (len(TASKS) + 5)]
    for proto in PROTOCOLS:
        for side in ("R", "L"):
            mine = [r for r in rows if r["protocol"] == proto and r["side"] == side]
            if not mine:
                continue
            cells = []
            for task in TASKS:
                v = [float(r["arm_rms_deg"]) for r in mine if r["task"] == task]
                cells.append(f"{np.mean(v):.1f}" if v else "")
            conv = min(float(r["reachable_converged"]) for r in mine)
            over = sum(int(r["over_speed"]) for r in mine)
            out = sum(int(r["outside_limits"]) for r in mine)
            lines.append(
                f"| {proto} | {side} | " + " | ".join(cells) + f" | {100 * conv:.1f} % (worst) "
                f"| {over} | {out} |"
            )
    return "\n".join(lines)


def main() -> int:
    import rhubm_qp
    from rhubm_qp.body.anatomical_ranges import anatomical_ranges
    from rhubm_qp.body.joint_speeds import human_speed_limits
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.prediction import hand_path, predict
    from rhubm_qp.prediction.hand_input import MIRROR

    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--folds", required=True, help="the fold priors' folder (made with --fit)")
    ap.add_argument("--participants", default=None)
    ap.add_argument("--protocols", default=",".join(PROTOCOLS))
    ap.add_argument("--sides", default="R,L")
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--fit", action="store_true", help="fit the missing fold priors")
    ap.add_argument("--summary", action="store_true", help="print the table of --out, run nothing")
    args = ap.parse_args()
    if args.summary:
        print(summarise(Path(args.out)))
        return 0
    data = Path(args.data)
    priors = fold_priors(Path(args.folds), data, args.fit)
    dataset = open_dataset(data)
    everyone = sorted(open_dataset(data).participants)
    chosen = sorted(priors) if args.participants is None else args.participants.split(",")
    protocols = args.protocols.split(",")
    sides = args.sides.split(",")
    subjects = {p: [load(dataset, p, "drink", s).subject for s in ("R", "L")] for p in everyone}
    out = Path(args.out)
    done = set()
    if out.exists():
        with out.open() as f:
            done = {
                (r["participant"], r["side"], r["task"], r["protocol"]) for r in csv.DictReader(f)
            }
    new = not out.exists()
    fh = out.open("a", newline="")
    w = csv.writer(fh)
    if new:
        w.writerow(
            [
                "participant",
                "side",
                "task",
                "protocol",
                "arm_rms_deg",
                "converged",
                "reachable_converged",
                "over_speed",
                "outside_limits",
                "seconds",
            ]
        )
    speed = human_speed_limits()
    anat = anatomical_ranges()
    for pid in chosen:
        prior = str(priors[pid])
        ratios = fold_ratios(subjects, [p for p in everyone if p != pid])
        for side in sides:
            for task in TASKS:
                trial = load(dataset, pid, task, side)
                valid_all = ~np.asarray(trial.flags, bool)
                start = int(np.argmax(valid_all))
                q_meas = np.asarray(trial.q)[start:]
                valid = valid_all[start:]
                t = np.asarray(trial.time)[start:]
                h = trial.hand[start:]
                s = trial.subject
                for proto in protocols:
                    if (pid, side, task, proto) in done:
                        continue
                    t0 = time.time()
                    pos_only = proto.endswith(("_pos", "_pos1"))
                    known = None
                    if proto.endswith("_pos1"):  # the first frame's measured orientation
                        known = h[0, :3, :3] if side == "R" else MIRROR @ h[0, :3, :3] @ MIRROR
                    # the HAND input: the measured hand in the base frame (a left hand
                    # un-mirrored, as a user gives it)
                    path = hand_path(t, h[:, :3, 3], rotation=None if pos_only else h[:, :3, :3])
                    if side == "L":
                        path = path.mirrored()
                    unreach = np.zeros(len(t), bool)
                    if proto == "A":
                        res = rhubm_qp.track(
                            trial.model, h, q_meas[0], method="qp_human", prior=prior, time=t
                        )
                        q = res.q
                        conv = res.converged
                    else:
                        kw: dict = {"ratios": "winter"}
                        if proto.startswith("L5"):
                            kw = dict(
                                upper_arm=s.upper_arm,
                                forearm=s.forearm,
                                hand_length=s.hand,
                                shoulder_width=2 * s.shoulder_offset,
                                torso_height=s.torso_height,
                            )
                        elif proto.startswith("R"):
                            kw = {"ratios": ratios}
                        p = predict(
                            path,
                            height=s.height,
                            mass=s.mass,
                            side=side,
                            prior=prior,
                            allow_unreachable=True,
                            task=task,
                            start_orientation=known,
                            **kw,
                        )
                        q = p.q
                        conv = p.result.converged
                        unreach = p.unreachable
                    dq = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
                    over = int(np.count_nonzero(np.any(dq > speed * (1 + 1e-6), axis=1)))
                    outside = int(
                        np.count_nonzero(
                            np.any((q < anat.lower - 1e-9) | (q > anat.upper + 1e-9), axis=1)
                        )
                    )
                    reach_ok = ~unreach
                    row = [
                        pid,
                        side,
                        task,
                        proto,
                        f"{arm_rms(q, q_meas, valid):.4f}",
                        f"{conv.mean():.5f}",
                        f"{conv[reach_ok].mean() if reach_ok.any() else 1:.5f}",
                        over,
                        outside,
                        f"{time.time() - t0:.1f}",
                    ]
                    w.writerow(row)
                    fh.flush()
                    print(*row, flush=True)
    fh.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
