"""Draw docs/images/outliers_swivel.png and print the per-arm table of the outliers (issue 28).

``python docs/make_outlier_figure.py FOLDS`` with ``FOLDS`` the ``OUT/folds`` of ``rhubm-qp
crossval ../shared/data/ue_adl --out OUT`` (``<fold>_<held out>/prior.npz``: each fold's prior
trained without its held-out person, both arms). The prior alone, no IK: per participant and
arm, the fold prior's mean 7-arm-joint RMS, its swivel error (its elbow target against the
measured elbow, about the measured shoulder-wrist axis), split into the bias (the mean signed
error over every frame of the arm: a constant offset of the person's arm plane) and the spread
around it, and the marker fit's median misses at the shoulder, elbow and wrist [mm]. The figure:
the swivel angle over time of the two worst arms' first trial of each task, measured, the
shared prior, and the personal prior adapted on the same arm's other tasks.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from rhubm_qp.body.swivel import swivel_angle, swivel_error
from rhubm_qp.datasets import open_dataset
from rhubm_qp.datasets.trial_cache import load_trial, resolve_cache
from rhubm_qp.evaluate.training_data import collect_training_trials
from rhubm_qp.prior import load_prior
from rhubm_qp.prior.personal import personalise_prior

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
TASKS = ("reach_across", "comb_hair", "drink", "forward_reach")
folds = Path(sys.argv[1])
trials, _ = collect_training_trials(DATA)
people = sorted({t.participant for t in trials})
dataset, cache = open_dataset(DATA), resolve_cache(None)


def swivels(prior, t):
    """Times, measured and predicted swivel [deg], signed error [deg], arm RMS [deg]."""
    keep = t.valid & np.all(np.isfinite(t.q), axis=1)
    q = t.q[keep]
    lm = t.model.landmarks(q)
    pred = prior.predict(t.model, t.model.hand_pose(q))
    elbow = lm["shoulder"] + float(t.model.subject.upper_arm + t.model.subject.forearm) * pred.elbow
    measured = (lm["shoulder"], lm["elbow"], lm["wrist"])
    err = swivel_error(measured, (lm["shoulder"], elbow, lm["wrist"]))
    arm = np.rad2deg(np.sqrt(np.mean((pred.q - q)[:, 3:] ** 2, axis=0))).mean()
    return (
        t.time[keep],
        np.rad2deg(swivel_angle(*measured)),
        np.rad2deg(swivel_angle(lm["shoulder"], elbow, lm["wrist"])),
        np.rad2deg(err),
        arm,
    )


def fold_prior(person):
    return load_prior(folds / f"{people.index(person) + 1}_{person}" / "prior.npz")


rows = []
for person in people:
    prior = fold_prior(person)
    for side in ("R", "L"):
        mine = [t for t in trials if t.participant == person and t.side == side]
        errs, arms, fits = [], [], []
        for t in mine:
            *_, err, arm = swivels(prior, t)
            errs.append(err)
            arms.append(arm)
            fit = load_trial(dataset, person, t.task, t.number, side, cache).fit
            misses = (fit.shoulder_error, fit.elbow_error, fit.wrist_error)
            fits.append([np.nanmedian(m) * 1e3 for m in misses])
        e = np.concatenate(errs)
        e = e[np.isfinite(e)]
        rows.append((np.mean(arms), person, side, np.sqrt(np.mean(e**2)), e.mean(), e.std(), fits))
rows.sort(reverse=True)
print("| participant | arm | arm RMS [deg] | swivel RMS | bias | spread | fit s/e/w [mm] |")
print("|---|---|---|---|---|---|---|")
for arm, person, side, rms, bias, spread, fits in rows:
    f = " / ".join(f"{v:.0f}" for v in np.mean(fits, axis=0))
    print(f"| {person} | {side} | {arm:.2f} | {rms:.1f} | {bias:+.1f} | {spread:.1f} | {f} |")
worst = rows[:2]
fig, axes = plt.subplots(len(worst), 4, figsize=(16, 3.6 * len(worst)), squeeze=False)
for i, (_, person, side, *_) in enumerate(worst):
    prior = fold_prior(person)
    for j, task in enumerate(TASKS):
        t = next(
            t
            for t in trials
            if (t.participant, t.side, t.task, t.number) == (person, side, task, 1)
        )
        others = [
            u for u in trials if u.participant == person and u.side == side and u.task != task
        ]
        time, measured, shared, *_ = swivels(prior, t)
        personal = swivels(personalise_prior(prior, others), t)[2]
        ax = axes[i, j]
        ax.plot(time, measured, "k", label="measured")
        ax.plot(time, shared, "C0", label=f"shared prior (without {person})")
        ax.plot(time, personal, "C1", label="personal prior (other tasks only)")
        ax.set_title(f"{person} {'right' if side == 'R' else 'left'} arm, {task} #1")
        ax.set_xlabel("time [s]")
        if j == 0:
            ax.set_ylabel("swivel angle [deg]")
            ax.legend(fontsize=7)
fig.tight_layout()
out = Path(__file__).resolve().parent / "images" / "outliers_swivel.png"
fig.savefig(out, dpi=80)
print(f"written: {out}")
