"""A person's own prior: the shared prior adapted to one person from a few of their movements.

:func:`personalise_prior` takes a shared prior (trained on other people) and measured trials of
one person, and fits a **residual on the shared prior**: a ridge regression of the person's
residuals ``y - prior(x)`` (the 13 targets: the 10 joint angles and the scaled elbow offset)
on the shared prior's own design (its RBF centres and width, the linear and constant columns),

``beta = (Phi^T Phi + lam n I)^-1 Phi^T (Y - prior(X))``, the personal prior ``prior(x) +
Phi(x) beta``,

so the personal prior is a prior of the same form and file (its coefficients ``coef + beta``),
as fast per step as the shared one, and only the penalty ``lam`` is learned besides. With a
large ``lam`` it tends to the shared prior; the constant column carries a per-person offset
(the person's typical swivel and axial rotation), the others how it varies over the workspace.
The candidates also hold a plain shrunk offset (``s * mean residual``) and the shared prior
unchanged (``"none"``).

**Choosing by measurement, inside the person's data.** The candidate is chosen by leave-one-
group-out over the person's trials given: a group is a task when they span two or more tasks
(so the choice is scored on a task it did not see, as the adapted prior will be used), else a
trial; the score is the prior's own RMS over the 7 arm joints on the held-out group. With one
trial there is nothing to choose on: :data:`DEFAULT_CHOICE`.

Why this family (leave-one-participant-out on the 8 shipped people, both arms, the base prior
of each fold trained without the person, adapted on the person's same-arm trials of the other
three tasks, scored on the fourth; the prior alone, mean 7-arm-joint RMS): shared prior 5.74
deg; offset shrunk by 0.5-0.75: 4.92-4.77; residual ridge at a fixed ``lam`` 0.1 / 0.3 / 1 / 3 /
10: 4.46 / 4.31 / 4.29 / 4.35 / 4.49; the choice per person and arm inside their other tasks, as
here: 4.48, a little behind the best fixed penalties, which were picked on the held-out people
and so are not a fair choice (docs, *Personalising*). Tracked with ``qp_human`` it is 0.4-1.4 deg
better than the shared prior on every task.

The result lists the person among its participants and records, in ``metadata["personal"]``,
who and which trials it was adapted on (participant, sides, tasks, trials), the choice and the
inner scores, and the shared prior's participants: a method reading it marks as training data
exactly the trials it learned from (:mod:`rhubm_qp.ik.human`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import PriorError
from rhubm_qp.prior.posture_prior import (
    ARM_COLUMNS,
    PosturePrior,
    TrainingTrial,
    training_targets,
)
from rhubm_qp.prior.rbf_ridge import RBFRidge

Array = NDArray[np.float64]

#: The ridge penalties of the residual tried (``lam * n`` on every coefficient).
RIDGE_LAMS: tuple[float, ...] = (0.1, 0.3, 1.0, 3.0, 10.0)
#: The shrink factors of the plain offset tried.
OFFSET_SHRINKS: tuple[float, ...] = (0.5, 0.75)
#: The choice when there is nothing to choose on (one trial).
DEFAULT_CHOICE: tuple[str, float] = ("ridge", 1.0)
#: Every ``stride``-th reliable frame enters the residual fit (100 Hz data, low-passed).
PERSONAL_STRIDE = 2


def _rows(prior: PosturePrior, trials: Sequence[TrainingTrial]) -> tuple[Array, Array, list[str]]:
    """Features, targets and the group (task, else trial) of every reliable frame."""
    xs, ys, groups = [], [], []
    tasks = {t.task for t in trials}
    for i, t in enumerate(trials):
        q = np.asarray(t.q, dtype=float)
        if q.ndim != 2 or q.shape[1] != 10:
            raise PriorError(f"{t.participant}: q must be (N, 10), got {q.shape}")
        keep = np.ones(q.shape[0], bool) if t.valid is None else np.asarray(t.valid, bool)
        keep = keep & np.all(np.isfinite(q), axis=1)
        if not keep.any():
            continue
        q = q[keep]
        xs.append(prior.features.compute(t.model, t.model.hand_pose(q), task=t.task))
        ys.append(training_targets(t.model, q))
        group = str(t.task) if len(tasks) > 1 else f"{t.task} #{t.number if t.number else i}"
        groups += [group] * q.shape[0]
    if not xs:
        raise PriorError("personalising: no usable frame in the person's trials")
    return np.vstack(xs), np.vstack(ys), groups


#: The residual kinds fitted by ridge, and which design columns each uses: ``ridge`` all (the
#: RBF, linear and constant columns), ``bounded`` the RBF and constant columns only (no linear
#: trend: far from the person's frames the residual tends to a constant offset).
RIDGE_KINDS: tuple[str, ...] = ("ridge", "bounded")


def _columns(prior: PosturePrior, kind: str) -> NDArray[np.intp]:
    reg = prior.regressor
    m, f = reg.centres.shape
    if kind == "bounded":
        return np.r_[np.arange(m), m + f]
    return np.arange(m + f + 1)


def _residual_coef(prior: PosturePrior, x: Array, r: Array, kind: str, value: float) -> Array:
    """The coefficients ``beta`` (M + F + 1, 13) added to the shared prior's."""
    reg = prior.regressor
    beta = np.zeros_like(reg.coef)
    if kind == "none":
        return beta
    if kind == "offset":
        beta[-1] = value * r.mean(axis=0)  # the constant column
        return beta
    cols = _columns(prior, kind)
    phi = reg.design(x)[:, cols]
    gram = phi.T @ phi
    gram[np.diag_indices_from(gram)] += value * phi.shape[0]
    beta[cols] = np.linalg.solve(gram, phi.T @ r)
    return beta


def _inner_scores(
    base: PosturePrior,
    x: Array,
    r: Array,
    g: NDArray[Any],
    labels: Sequence[str],
    options: Sequence[tuple[str, float]],
    stride: int,
) -> dict[str, float]:
    """Mean over the held-out groups of each candidate's arm RMS [deg] (the design built once,
    one eigendecomposition per group and residual kind for every penalty)."""
    full = base.regressor.design(x)
    per: dict[str, list[float]] = {f"{kind}:{value:g}": [] for kind, value in options}
    kinds = [k for k in RIDGE_KINDS if any(kind == k for kind, _ in options)]
    for label in labels:
        held = g == label
        fit = np.flatnonzero(~held)[::stride]
        solved = {}
        for k in kinds:
            phi = full[:, _columns(base, k)]
            eigvals, eigvecs = np.linalg.eigh(phi[fit].T @ phi[fit])
            solved[k] = (phi, np.maximum(eigvals, 0.0), eigvecs, eigvecs.T @ (phi[fit].T @ r[fit]))
        for kind, value in options:
            if kind in solved:
                phi, eigvals, eigvecs, projected = solved[kind]
                beta = eigvecs @ (projected / (eigvals + value * fit.size)[:, None])
                predicted = phi[held] @ beta
            elif kind == "offset":
                predicted = np.broadcast_to(value * r[fit].mean(axis=0), r[held].shape)
            else:
                predicted = np.zeros_like(r[held])
            per[f"{kind}:{value:g}"].append(_arm_rms_deg(r[held] - predicted))
    return {k: float(np.mean(v)) for k, v in per.items()}


def _arm_rms_deg(err: Array) -> float:
    cols = list(ARM_COLUMNS)
    return float(np.rad2deg(np.sqrt(np.mean(err[:, cols] ** 2, axis=0))).mean())


def candidates() -> list[tuple[str, float]]:
    """What :func:`personalise_prior` chooses among: none, the offsets, the ridge penalties."""
    return [("none", 0.0), *(("offset", s) for s in OFFSET_SHRINKS)] + [
        ("ridge", lam) for lam in RIDGE_LAMS
    ]


def personalise_prior(
    base: PosturePrior,
    trials: Sequence[TrainingTrial],
    *,
    stride: int = PERSONAL_STRIDE,
    choices: Sequence[tuple[str, float]] | None = None,
    command: str = "",
) -> PosturePrior:
    """The shared prior ``base`` adapted to the one person of ``trials`` (module docstring).

    Args:
        base: The shared prior (its IK gains, velocity limits and lookup table are kept).
        trials: Measured trials of one participant (any tasks, arms: a left arm mirrored, as
            the data sets read it).
        stride: Every stride-th reliable frame enters the fit.
        choices: The candidates (default :func:`candidates`).
        command: How it was made (stored in the metadata).

    Raises:
        PriorError: No trial, trials of several participants, no usable frame.
    """
    trials = list(trials)
    people = sorted({t.participant for t in trials})
    if len(people) != 1:
        raise PriorError(
            f"personalising needs the trials of one participant, got {people or 'none'}"
        )
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise PriorError(f"personalise stride: expected an integer >= 1, got {stride!r}")
    person = people[0]
    t0 = time.perf_counter()
    options = list(candidates() if choices is None else choices)
    for kind, value in options:
        if kind not in ("none", "offset", *RIDGE_KINDS) or not (
            math.isfinite(value) and value >= 0.0
        ):
            raise PriorError(f"personalise: unknown candidate {(kind, value)!r}")
    x, y, groups = _rows(base, trials)
    r = y - base.regressor.predict(x)
    g = np.asarray(groups)
    labels = list(dict.fromkeys(groups))
    scores: dict[str, float] = {}
    if len(labels) > 1 and len(options) > 1:
        scores = _inner_scores(base, x, r, g, labels, options, stride)
        best = min(scores, key=lambda k: scores[k])
        kind, value = best.split(":")[0], float(best.split(":")[1])
    else:
        kind, value = options[0] if len(options) == 1 else DEFAULT_CHOICE
    fit = np.arange(x.shape[0])[::stride]
    beta = _residual_coef(base, x[fit], r[fit], kind, value)
    reg = base.regressor
    regressor = RBFRidge(reg.centres, reg.gamma, reg.coef + beta, reg.mean, reg.lam)
    sides = sorted({t.side for t in trials if t.side is not None})
    record: dict[str, Any] = {
        "participant": person,
        "sides": sides,
        "tasks": sorted({str(t.task) for t in trials if t.task is not None}),
        "trials": [f"{t.participant} {t.task} #{t.number} ({t.side})" for t in trials],
        "method": {
            "none": "shared prior",
            "offset": "offset",
            "ridge": "residual ridge",
            "bounded": "bounded residual ridge",
        }[kind],
        "choice": kind,
        "value": value,
        "inner_groups": labels,
        "inner_scores_deg": {k: round(v, 4) for k, v in scores.items()},
        "frames": int(fit.size),
        "base_participants": list(base.participants),
        "base_created": base.metadata.get("created", ""),
        "seconds": round(time.perf_counter() - t0, 2),
    }
    participants = tuple(dict.fromkeys((*base.participants, person)))
    meta = {**dict(base.metadata), "personal": record}
    if command:
        meta["personal_command"] = command
    return PosturePrior(base.features, regressor, participants, meta, base.ik, base.lookup)


def personal_record(prior: Any) -> Mapping[str, Any] | None:
    """The ``metadata["personal"]`` record of a personal prior, None for a shared one."""
    record = getattr(prior, "metadata", {}).get("personal")
    return record if isinstance(record, Mapping) else None


def learned_trials(prior: Any) -> tuple[tuple[str, ...], tuple[tuple[str, str, str], ...]]:
    """``(shared participants, personal (participant, side, task) triples)`` a prior learned
    from: for a shared prior its participants and none; for a personal prior the shared
    prior's participants and the person's arms and tasks it was adapted on."""
    record = personal_record(prior)
    if record is None:
        return tuple(getattr(prior, "participants", ()) or ()), ()
    person = str(record.get("participant", ""))
    shared = tuple(str(p) for p in record.get("base_participants", ()))
    triples = []
    for text in record.get("trials", ()):
        # "<participant> <task> #<n> (<side>)"
        parts = str(text).split()
        if len(parts) >= 4 and parts[0] == person:
            triples.append((person, parts[-1].strip("()"), parts[1]))
    return shared, tuple(dict.fromkeys(triples))


__all__ = [
    "DEFAULT_CHOICE",
    "OFFSET_SHRINKS",
    "PERSONAL_STRIDE",
    "RIDGE_LAMS",
    "candidates",
    "learned_trials",
    "personal_record",
    "personalise_prior",
]
