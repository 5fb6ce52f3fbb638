"""A fast stand-in for ``qp_human`` when fitting its gains: the same step in closed form,
every trial of every person as one batch.

Per trajectory point ``k`` (from the measured start posture at ``k = 0``) and iteration, with
the hand task hard and no inequality active, ``qp_human``'s QP (:mod:`rhubm_qp.ik.human`) is
the equality-constrained least-squares step

.. math::

    \\min_{dq}\\ \\tfrac12 \\sum_j w_j (q_j + dq_j - q_{t,j})^2
        + \\tfrac12 c_E |E(q) + J_E dq - E_t|^2 \\quad \\text{s.t.}\\quad J dq = e

(the prior's targets carrying the start offset of the gains, as
:class:`~rhubm_qp.tasks.FramePrior` forms them) solved here through its KKT system for all rows
at once (:class:`~rhubm_qp.body.kinematics.multi.
MultiChain`), with the tracker's rules: the error subdivided to 10 mm / 5 deg per iteration,
at least one step per point (the prior moves the posture even where the hand is already on
target), iterations until 1 mm / 1 deg or ``max_iter``. What it leaves out are the velocity
and anatomical limits, which on the shipped data change the mean arm RMS by less than 0.01
deg (issue-11 research); it is a surrogate for choosing gains, not a method.

**Cost.** The gain search runs it about 30 times on every training trial (a fold of the shipped
data: 112 trials, 1336 points). Each point computes only the rows that still move: the trials
not past their end, and after the first step those not yet within the tolerances (a row within
them stays there: its posture no longer changes), through
:meth:`~rhubm_qp.body.kinematics.multi.MultiChain.subset`. Every row's numbers are its own
(batched products, a batched solve), so a row's postures are bit for bit those it gets alone
or in the full batch (``tests/test_human.py``); on that fold a pass costs 2-3x less than with
every row at every iteration, with the same postures to the bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import LANDMARK_FRAME, NUM_JOINTS
from rhubm_qp.body.kinematics.multi import MultiChain
from rhubm_qp.body.rotations import log_so3
from rhubm_qp.prior.gains import IKGains

Array = NDArray[np.float64]

#: The tracker's subdivision (rhubm_qp.ik.tracking): largest error per iteration [m], [rad].
STEP_POSITION_M = 0.010
STEP_ANGLE_RAD = math.radians(5.0)
#: Regularisation of the KKT system's lower block (the hand task stays hard to ~1e-12).
KKT_DAMPING = 1e-12

_ELBOW, _SHOULDER = LANDMARK_FRAME["elbow"], LANDMARK_FRAME["shoulder"]


@dataclass(frozen=True)
class SurrogateTrial:
    """One trial for the surrogate.

    Attributes:
        model: The person's model.
        hand: Target hand poses (N, 4, 4) [m].
        q0: Start posture [rad] (10,).
        q_star: The prior's postures (N, 10) [rad].
        elbow: The prior's scaled elbow offsets (N, 3) (elbow - shoulder) / L.
        q_measured: Measured postures (N, 10) [rad] (scoring), or None.
        valid: Frames to score (N,), or None (all).
    """

    model: Any
    hand: Array
    q0: Array
    q_star: Array
    elbow: Array
    q_measured: Array | None = None
    valid: NDArray[np.bool_] | None = None


def _wrap(a: Array) -> Array:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _pad(arrays: Sequence[Array], length: int) -> Array:
    out = np.empty((len(arrays), length, *arrays[0].shape[1:]))
    for b, a in enumerate(arrays):
        out[b, : a.shape[0]] = a
        out[b, a.shape[0] :] = a[-1]
    return out


_DAMPED = -KKT_DAMPING * np.eye(6)


def _start_frames(
    chain: MultiChain,
    q: Array,
    live: NDArray[np.intp],
    kept: NDArray[np.bool_],
    kept_frames: Array,
    kept_hand: Array,
) -> tuple[Array, Array]:
    """``(hand, frames)`` of the live rows at their postures ``q`` (a point's first
    iteration): a row's kept frames (:func:`track_surrogate`), the others' computed."""
    reuse = kept[live]
    if not reuse.any():
        return chain.hand_and_frames(q)
    hand, frames = kept_hand[live], kept_frames[live]
    if not reuse.all():
        fresh = np.nonzero(~reuse)[0]
        hand[fresh], frames[fresh] = chain.subset(fresh).hand_and_frames(q[fresh])
    return hand, frames


def track_surrogate(
    trials: Sequence[SurrogateTrial],
    gains: IKGains | Sequence[IKGains],
    *,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    max_iter: int = 8,
) -> list[Array]:
    """The postures (N, 10) [rad] of every trial (module docstring).

    ``gains``: one for every trial, or one per trial (the blend and the weights may differ
    between rows, the elbow cost may not: :func:`surrogate_scores` runs several gain searches'
    candidates as one batch). A row's postures are those it gets alone with its gains, bit for
    bit.

    Raises:
        ValueError: Not one gain per trial, or gains of different elbow costs.
    """
    per_row = [gains] * len(trials) if isinstance(gains, IKGains) else list(gains)
    if len(per_row) != len(trials) or not trials:
        raise ValueError(
            f"track_surrogate: {len(per_row)} gains for {len(trials)} trials (one, or one per "
            "trial, and at least one trial)"
        )
    if len({float(g.elbow_cost) for g in per_row}) != 1:
        raise ValueError("track_surrogate: the rows' gains must share one elbow cost")
    chain = MultiChain([t.model for t in trials])
    lengths = np.array([t.hand.shape[0] for t in trials])
    steps = int(lengths.max())
    target = _pad([t.hand for t in trials], steps)
    q_star = _pad([t.q_star for t in trials], steps)
    elbow_rel = _pad([t.elbow for t in trials], steps)
    arm = np.array([float(t.model.subject.upper_arm + t.model.subject.forearm) for t in trials])
    rows = len(trials)
    w_rows = np.array([g.weights for g in per_row], dtype=float)  # (rows, 10)
    alpha_rows = np.array([float(g.alpha) for g in per_row])
    c_e = float(per_row[0].elbow_cost)
    q = np.stack([np.asarray(t.q0, dtype=float) for t in trials])
    k_rows = np.array([float(g.start_offset) for g in per_row])  # each row's start offset
    moved = k_rows > 0.0
    if moved.any():  # the start posture's residual carried (rhubm_qp.tasks.FramePrior)
        _, frames0 = chain.hand_and_frames(q)
        measured = (frames0[:, _ELBOW, :3, 3] - frames0[:, _SHOULDER, :3, 3]) / arm[:, None]
        share = k_rows[moved, None, None]
        q_star[moved] = q_star[moved] + share * _wrap(q[moved] - q_star[moved, 0])[:, None]
        elbow_rel[moved] = (
            elbow_rel[moved] + share * (measured[moved] - elbow_rel[moved, 0])[:, None]
        )
    out = np.empty((rows, steps, NUM_JOINTS))
    out[:, 0] = q
    tol_p, tol_r = tol_mm * 1e-3, math.radians(tol_deg)
    diag = np.arange(NUM_JOINTS)
    everyone = np.arange(rows)
    # The frames of the posture a row ended its last point with, where it did not move after
    # them (it stopped within the tolerances): the next point starts from that posture, so
    # its first iteration takes them instead of computing them again (the same numbers).
    kept_frames = np.empty((rows, NUM_JOINTS + 1, 4, 4))
    kept_hand = np.empty((rows, 4, 4))
    kept = np.zeros(rows, bool)
    for k in range(1, steps):
        # Only the rows that still move are computed (module docstring, *Cost*): the trials
        # not past their end, then at each iteration those not yet within the tolerances.
        live = everyone[lengths > k] if lengths.min() <= k else everyone
        sub = chain if live.shape[0] == rows else chain.subset(live)
        q_live = q[live]
        alpha, w_live = alpha_rows[live, None], w_rows[live]
        qt = q_live + alpha * _wrap(q_star[live, k] - q_live)
        goal = target[live, k]
        e_target: Array | None = None
        moving = np.arange(live.shape[0])  # positions in ``live`` of the rows computed
        for it in range(max_iter):
            if it == 0:
                part = sub
                hand, frames = _start_frames(sub, q_live, live, kept, kept_frames, kept_hand)
            elif moving.shape[0] < live.shape[0]:
                part = sub.subset(moving)
                hand, frames = part.hand_and_frames(q_live[moving])
            else:
                part = sub
                hand, frames = sub.hand_and_frames(q_live)
            if c_e > 0.0 and e_target is None:  # iteration 0: the frames at the point's start
                e_start, s_start = frames[:, _ELBOW, :3, 3], frames[:, _SHOULDER, :3, 3]
                e_target = e_start + alpha * (
                    s_start + arm[live, None] * elbow_rel[live, k] - e_start
                )
            error = np.empty((moving.shape[0], 6))
            error[:, :3] = goal[moving, :3, 3] - hand[:, :3, 3]
            error[:, 3:] = log_so3(goal[moving, :3, :3] @ np.swapaxes(hand[:, :3, :3], 1, 2))
            squared = error * error
            pe = np.sqrt(squared[:, :3].sum(axis=1))  # np.linalg.norm's sum, without its checks
            ae = np.sqrt(squared[:, 3:].sum(axis=1))
            if it > 0:  # a row within the tolerances stays there (its posture stops moving)
                keep = ~((pe <= tol_p) & (ae <= tol_r))
                done = live[moving[~keep]]
                kept_frames[done], kept_hand[done], kept[done] = frames[~keep], hand[~keep], True
                if not keep.any():
                    break
                if not keep.all():
                    moving, frames, hand = moving[keep], frames[keep], hand[keep]
                    error, pe, ae = error[keep], pe[keep], ae[keep]
                    part = part.subset(np.nonzero(keep)[0])
            jac = part.jacobian(frames, hand)
            count = moving.shape[0]
            scale = np.maximum(pe / STEP_POSITION_M, ae / STEP_ANGLE_RAD)
            command = error / np.where(scale > 1.0, np.ceil(scale), 1.0)[:, None]
            here = q_live[moving]
            kkt = np.zeros((count, 16, 16))  # the Hessian built in its upper-left block
            hess = kkt[:, :10, :10]
            w = w_live[moving]
            hess[:, diag, diag] = w
            rhs = np.empty((count, 16, 1))
            grad = rhs[:, :10, 0]
            np.multiply(w, qt[moving] - here, out=grad)
            if c_e > 0.0 and e_target is not None:
                je = part.point_jacobian(frames, _ELBOW)
                hess += c_e * np.swapaxes(je, 1, 2) @ je
                grad += c_e * np.einsum(
                    "bji,bj->bi", je, e_target[moving] - frames[:, _ELBOW, :3, 3]
                )
            hess[:, diag, diag] += 1e-12  # a zero weight must not make the system singular
            kkt[:, 10:, 10:] = _DAMPED
            kkt[:, :10, 10:] = np.swapaxes(jac, 1, 2)
            kkt[:, 10:, :10] = jac
            rhs[:, 10:, 0] = command
            dq = np.linalg.solve(kkt, rhs)[:, :10, 0]
            q_live[moving] = here + dq
            kept[live[moving]] = False  # moved: its frames are no longer its posture's
        q[live] = q_live
        out[:, k] = q
    return [out[b, : lengths[b]] for b in range(rows)]


def arm_rms_deg(trial: SurrogateTrial, q: Array) -> float:
    """Mean over the 7 arm joints of the RMS [deg] against the measured angles (valid frames)."""
    if trial.q_measured is None:
        raise ValueError("arm_rms_deg: the trial has no measured angles")
    keep = np.ones(q.shape[0], bool) if trial.valid is None else np.asarray(trial.valid, bool)
    diff = q[keep] - trial.q_measured[keep]
    return float(np.rad2deg(np.sqrt(np.mean(diff**2, axis=0))[3:]).mean())


def surrogate_score(trials: Sequence[SurrogateTrial], gains: IKGains, **options: Any) -> float:
    """Mean over the trials of :func:`arm_rms_deg` of :func:`track_surrogate`'s postures."""
    tracked = track_surrogate(trials, gains, **options)
    return float(np.mean([arm_rms_deg(t, q) for t, q in zip(trials, tracked, strict=True)]))


def surrogate_scores(
    problems: Sequence[tuple[Sequence[SurrogateTrial], IKGains]], **options: Any
) -> list[float]:
    """:func:`surrogate_score` of every ``(trials, gains)``, all rows in one batch.

    Part of a pass's cost is per iteration, whatever the rows (the longest trial sets the
    number of points, and late points have few rows left): about a third of a pass over a
    fold of the shipped data, so that a batch of k such problems costs less than k passes.
    Every problem's score is the one it gets alone, to the bit (rows are independent:
    :func:`track_surrogate`). Problems of different elbow costs run as separate batches.
    """
    scores: list[float] = [0.0] * len(problems)
    by_cost: dict[float, list[int]] = {}
    for i, (_, gains) in enumerate(problems):
        by_cost.setdefault(float(gains.elbow_cost), []).append(i)
    for group in by_cost.values():
        rows = [t for i in group for t in problems[i][0]]
        per_row = [problems[i][1] for i in group for _ in problems[i][0]]
        tracked = iter(track_surrogate(rows, per_row, **options))
        for i in group:
            trials = problems[i][0]
            rms = [arm_rms_deg(t, next(tracked)) for t in trials]
            scores[i] = float(np.mean(rms))
    return scores


__all__ = [
    "KKT_DAMPING",
    "SurrogateTrial",
    "arm_rms_deg",
    "surrogate_score",
    "surrogate_scores",
    "track_surrogate",
]
