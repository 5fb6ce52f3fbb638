"""The screen of issue 28, item 2: what else the prior could see or do, on leave-one-participant-
out, cheaply (``docs/prior.md``, "The start offset, and what else was tried").

Each fold's prior is read from ``--folds`` (``OUT/folds`` of a ``rhubm-qp crossval --learn
prior`` run: ``<fold>_<held out>/prior.npz``, trained without the held-out person); a variant
that needs other features retrains the fold's regressor on the same seven people at that fold's
width and penalty (gamma 2, lam 1e-4 on the shipped data: every fold's inner choice). The held-
out person's trials (both arms, every task and trial) are tracked by the closed-form surrogate
of ``qp_human`` (:func:`rhubm_qp.prior.surrogate.track_surrogate`: the same steps without the
limits; on the shipped data within 0.1 deg of the QP's mean arm RMS, ``tests/test_human.py``
checks it against the tracker) with the fold's gains, and scored as ``evaluate`` scores
(reliable frames from the first reliable one): the mean 7-arm-joint RMS [deg] over the held-out
people per arm and task, the elbow-position [mm] and swivel [deg] errors per task.

This is a screen, not the accuracy: the extra features' weights, the smoothing width and the
alpha multiplier of the start-offset variants (the folds' gains were fitted without an offset)
were set here by hand and compared on the held-out people. What won is judged by ``rhubm-qp
crossval``, which fits everything inside the training folds.

Usage: ``python benchmarks/prior_variants_lopo.py --folds CV/folds [--variants a,b,...]``
(names: :data:`VARIANTS`; 15-50 s a variant on 2 shared cores, those that retrain longer).
"""

from __future__ import annotations

import argparse
import collections
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d

from rhubm_qp.evaluate.measures import posture_errors
from rhubm_qp.evaluate.training_data import collect_training_trials
from rhubm_qp.prior import load_prior
from rhubm_qp.prior.features import PriorFeatures
from rhubm_qp.prior.gains import IKGains
from rhubm_qp.prior.posture_prior import training_targets
from rhubm_qp.prior.rbf_ridge import kept_centres, kept_statistics
from rhubm_qp.prior.surrogate import SurrogateTrial, track_surrogate

TASKS = ("reach_across", "comb_hair", "drink", "forward_reach")
FEATURES = PriorFeatures()

#: name: (extra feature, its weight, start offset, alpha multiplier, smoothing sigma [frames],
#: elbow-cost multiplier, one model per arm)
VARIANTS: dict[str, tuple[str, float, float, float, float, float, bool]] = {
    "baseline": ("", 0.0, 0.0, 1.0, 0.0, 1.0, False),
    "offset_alpha1": ("", 0.0, 1.0, 1.0, 0.0, 1.0, False),
    "offset_half": ("", 0.0, 0.5, 3.0, 0.0, 1.0, False),
    "offset": ("", 0.0, 1.0, 3.0, 0.0, 1.0, False),
    "offset+smooth10": ("", 0.0, 1.0, 3.0, 10.0, 1.0, False),
    "offset+smooth25": ("", 0.0, 1.0, 3.0, 25.0, 1.0, False),
    "offset+velocity0.1": ("velocity", 0.1, 1.0, 3.0, 0.0, 1.0, False),
    "offset+velocity0.3": ("velocity", 0.3, 1.0, 3.0, 0.0, 1.0, False),
    "offset+direction0.3": ("direction", 0.3, 1.0, 3.0, 0.0, 1.0, False),
    "offset+from0.5": ("from", 0.5, 1.0, 3.0, 0.0, 1.0, False),
    "offset+phase0.5": ("phase", 0.5, 1.0, 3.0, 0.0, 1.0, False),
    "offset+side0.3": ("side", 0.3, 1.0, 3.0, 0.0, 1.0, False),
    "offset+side1": ("side", 1.0, 1.0, 3.0, 0.0, 1.0, False),
    "offset+elbow0": ("", 0.0, 1.0, 3.0, 0.0, 0.0, False),
    "offset+elbow4": ("", 0.0, 1.0, 3.0, 0.0, 4.0, False),
    "offset+elbow10": ("", 0.0, 1.0, 3.0, 0.0, 10.0, False),
    "offset+own_arm": ("", 0.0, 1.0, 3.0, 0.0, 1.0, True),
    "own_arm": ("", 0.0, 0.0, 1.0, 0.0, 1.0, True),
    "velocity0.3": ("velocity", 0.3, 0.0, 1.0, 0.0, 1.0, False),
    "direction0.3": ("direction", 0.3, 0.0, 1.0, 0.0, 1.0, False),
}


def features(trial: Any, hand: np.ndarray, extra: str, weight: float) -> np.ndarray:
    """The prior's features of a whole trial's hand poses, with one extra feature (module
    docstring): the wrist centre's velocity [arm lengths / s] (smoothed over 3 frames), its
    direction (faded out below 0.2 arm lengths / s), where it started, the phase, the arm."""
    x = FEATURES.compute(trial.model, hand)
    n = x.shape[0]
    if not extra:
        return x
    if extra in ("velocity", "direction"):
        p = gaussian_filter1d(x[:, :3], 3, axis=0, mode="nearest")
        v = np.gradient(p, axis=0) * 100.0
        if extra == "direction":
            speed = np.linalg.norm(v, axis=1, keepdims=True)
            v = v / np.maximum(speed, 1e-2) * np.minimum(1.0, speed / 0.2)
        column = v
    elif extra == "from":
        column = np.repeat(x[:1, :3], n, axis=0)
    elif extra == "phase":
        column = np.linspace(0.0, 1.0, n)[:, None]
    elif extra == "side":
        column = np.full((n, 1), 1.0 if trial.side == "L" else 0.0)
    else:
        raise ValueError(f"unknown feature {extra!r}")
    return np.hstack([x, weight * column])


def _valid(trial: Any) -> np.ndarray:
    n = trial.q.shape[0]
    return np.ones(n, bool) if trial.valid is None else np.asarray(trial.valid, bool)


def retrain(
    trials: list[Any], extra: str, weight: float, gamma: float, lam: float, stride: int = 4
) -> Any:
    """The RBF ridge of ``train_prior`` (300 centres, seed 0) on ``trials`` with the feature."""
    xs, ys = [], []
    for t in trials:
        idx = np.nonzero(_valid(t) & np.all(np.isfinite(t.q), axis=1))[0][::stride]
        hand = t.model.hand_pose(t.q)
        xs.append(features(t, hand, extra, weight)[idx])
        ys.append(training_targets(t.model, t.q[idx]))
    x, y = np.vstack(xs), np.vstack(ys)
    return kept_statistics(x, y, kept_centres(x, 300, 0), gamma).solve(lam)


def run_variant(name: str, trials: list[Any], folds: Path) -> list[dict[str, Any]]:
    extra, weight, offset, alpha_x, smooth, elbow_x, own_arm = VARIANTS[name]
    people = sorted({t.participant for t in trials})
    rows_out = []
    for i, person in enumerate(people, start=1):
        prior = load_prior(folds / f"{i}_{person}" / "prior.npz")
        g = IKGains.from_dict(prior.ik)
        gains = IKGains(
            min(1.0, g.alpha * alpha_x),
            g.weights,
            g.elbow_cost * elbow_x,
            g.velocity_limits_deg_s,
            offset,
        )
        others = [t for t in trials if t.participant != person]
        hyper = prior.metadata.get("hyperparameters", {})
        gamma, lam = float(hyper.get("gamma", 2.0)), float(hyper.get("lam", 1e-4))
        if own_arm:
            models = {
                s: retrain([t for t in others if t.side == s], "", 0.0, gamma, lam) for s in "RL"
            }
        elif extra:
            shared = retrain(others, extra, weight, gamma, lam)
            models = {"R": shared, "L": shared}
        else:
            models = {"R": prior.regressor, "L": prior.regressor}
        mine = [t for t in trials if t.participant == person]
        rows = []
        for t in mine:
            valid = _valid(t)
            first = int(np.argmax(valid))
            q = np.asarray(t.q, float)
            hand = t.model.hand_pose(q)
            y = models[t.side].predict(features(t, hand, extra, weight))[first:]
            q_star, elbow = y[:, :10], y[:, 10:13]
            if smooth:
                q_star = gaussian_filter1d(q_star, smooth, axis=0, mode="nearest")
                elbow = gaussian_filter1d(elbow, smooth, axis=0, mode="nearest")
            rows.append(
                SurrogateTrial(
                    t.model, hand[first:], q[first], q_star, elbow, q[first:], valid[first:]
                )
            )
        for t, r, tracked in zip(mine, rows, track_surrogate(rows, gains), strict=True):
            keep = np.asarray(r.valid, bool)
            d = tracked[keep] - r.q_measured[keep]
            arm = float(np.rad2deg(np.sqrt(np.mean(d**2, axis=0))[3:]).mean())
            elbow_mm, swivel_deg = posture_errors(r.model, tracked, r.q_measured, keep)
            rows_out.append(
                {
                    "person": person,
                    "side": t.side,
                    "task": t.task,
                    "arm": arm,
                    "elbow": elbow_mm,
                    "swivel": swivel_deg,
                }
            )
    return rows_out


def summary(rows: list[dict[str, Any]]) -> dict[str, list[float]]:
    """Means over the held-out people (each person's trials averaged first)."""

    def mean(key: str, keep: Callable[[dict[str, Any]], bool]) -> float:
        per: dict[str, list[float]] = collections.defaultdict(list)
        for r in rows:
            if keep(r):
                per[r["person"]].append(r[key])
        return float(np.mean([np.mean(v) for v in per.values()]))

    out = {}
    for side in ("R", "L", "both"):
        out[side] = [
            mean(
                "arm",
                lambda r, task=task, side=side: r["task"] == task and side in ("both", r["side"]),
            )
            for task in TASKS
        ]
    out["elbow"] = [mean("elbow", lambda r, task=task: r["task"] == task) for task in TASKS]
    out["swivel"] = [mean("swivel", lambda r, task=task: r["task"] == task) for task in TASKS]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--folds", required=True, help="OUT/folds of crossval --learn prior")
    parser.add_argument("--data", default="../shared/data/ue_adl")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    args = parser.parse_args()
    trials, errors = collect_training_trials(args.data, cache=True)
    if errors:
        print("not read:", errors)
    print(
        "| variant | right: RA / CH / DR / FR | left: RA / CH / DR / FR | both, mean | "
        "elbow [mm] | swivel [deg] |\n|---|---|---|---|---|---|"
    )
    for name in args.variants.split(","):
        t0 = time.perf_counter()
        s = summary(run_variant(name, trials, Path(args.folds)))

        def fmt(values: list[float], digits: int = 2) -> str:
            return " / ".join(f"{v:.{digits}f}" for v in values)

        print(
            f"| {name} | {fmt(s['R'])} | {fmt(s['L'])} | {np.mean(s['both']):.2f} | "
            f"{fmt(s['elbow'], 0)} | {fmt(s['swivel'], 1)} |  ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )


if __name__ == "__main__":
    main()
