"""The hand's orientation for a position-only path: from the prior file's lookup table.

A hand marker gives the palm centre but not the hand frame. The estimate for each frame is the
mean orientation of the :data:`NEIGHBOURS` training frames whose palm centre, relative to the
upright shoulder centre and in units of the arm length (``(p - s0) / (D2 + D3)``, each
training person by their own model), is nearest to this frame's: the chordal mean (the
rotation nearest, in Frobenius norm, to the mean of the matrices, by SVD), after a Gaussian
smoothing of the mean matrices over :data:`SMOOTHING_S` seconds so that the estimate does not
jump between neighbours. The training frames are the lookup table stored with the prior
(:mod:`rhubm_qp.prior.lookup`: every 16th reliable frame of the training trials, their
postures and the people's lengths); the hand pose of each is its posture's forward kinematics.

**The neighbours** are the frames of the path's task when the table holds it (the hand
at the mouth is held otherwise than at a shelf), else all. Their number and the smoothing were
chosen by nested leave-one-participant-out on the shipped people (trial 1 of each task and arm
held out, the table's stride of 16; in each outer fold the grid same task or not x
5/15/40/80/160 neighbours x 0.05-0.3 s was scored on inner leave-one-out folds of the other
seven): every outer fold chose the same task, 6 of 8 chose 80 neighbours (2: 40) and all 0.2 s.
On the held-out people the orientation's RMS error fell from 24.3 deg (15 neighbours of every
task, 0.1 s, the first version) to 21.4 deg. Restricting the neighbours to the same arm too
(the table does not store it) gave 20.4 against 21.5 in a side study (the right arm 2-3 deg
better, the left comb hair and drink 1-2 deg worse); the trial's normalised time as a feature,
20.5 against 21.9 (it assumes a path that is one whole movement, which a user's path need not
be). Neither is used. From the palm position alone the orientation is known to about 20 deg.

The estimate is then tracked as the target orientation (hard, as a measured one): measured on
the shipped people by leave-one-participant-out it is what worked. The first version, the
orientation left free to the prior's posture terms (the hand task's orientation rows
dropped), let the forearm's pronation drift (``qp_human`` weighs pronation 0.01, since the
hand task holds it) and gave 12.6-15.6 deg 7-arm-joint RMS on ADL001 against 8.1-10.0 with
this estimate; a fixed point of the posture prior's own orientation started at the anatomical
one was 45 deg off (median) and gave 19-23 deg (docs, *Predicting*;
:func:`rhubm_qp.ik.cold_start.estimate_orientation`). ``orientation="free"`` of
:func:`rhubm_qp.predict` keeps the first version for comparison.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Training frames averaged per frame (chosen inside the training folds: module docstring).
NEIGHBOURS = 80
#: Standard deviation of the Gaussian smoothing of the estimate over time [s] (likewise).
SMOOTHING_S = 0.2


def nearest_rotation(m: Array) -> Array:
    """The rotations (N, 3, 3) nearest to matrices (N, 3, 3) (SVD, det +1)."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    u[:, :, -1] *= d[:, None]
    return np.asarray(u @ vt, dtype=np.float64)


def _table_frames(table: Any) -> tuple[Array, Array]:
    """(palm - upright shoulder) / arm length (M, 3) and hand rotations (M, 3, 3) of the
    lookup table's frames, each by its person's model."""
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.body.subject import Subject
    from rhubm_qp.prior.lookup import SUBJECT_FIELDS

    m = table.q.shape[0]
    rel = np.empty((m, 3))
    rot = np.empty((m, 3, 3))
    person = np.zeros(m, dtype=int) if table.person is None else np.asarray(table.person)
    for i, values in enumerate(table.subjects):
        rows = np.nonzero(person == i)[0]
        if rows.size == 0:
            continue
        model = UpperBodyModel(Subject(**dict(zip(SUBJECT_FIELDS, values, strict=True))))
        pose = model.hand_pose(table.q[rows])
        s0 = model.landmarks(np.zeros(10))["shoulder"]
        arm = float(model.subject.upper_arm + model.subject.forearm)  # type: ignore[operator]
        rel[rows] = (pose[:, :3, 3] - s0) / arm
        rot[rows] = pose[:, :3, :3]
    return rel, rot


def lookup_orientation(
    prior: Any, model: Any, position: Array, time: Array, task: str | None = None
) -> Array | None:
    """Estimated hand rotations (N, 3, 3) for palm positions (N, 3) [m] at times (N,) [s] of
    ``task`` (module docstring; the neighbours are that task's frames when the table holds at
    least :data:`NEIGHBOURS` of them, else all its frames), or None when the prior has no
    lookup table with the people's lengths."""
    from scipy.ndimage import gaussian_filter1d
    from scipy.spatial import cKDTree

    table = getattr(prior, "lookup", None)
    if table is None or not table.subjects:
        return None
    rel, rot = _table_frames(table)
    if task is not None and task in table.tasks:
        rows = np.nonzero(np.asarray(table.task) == table.tasks.index(task))[0]
        if rows.size >= NEIGHBOURS:
            rel, rot = rel[rows], rot[rows]
    s0 = model.landmarks(np.zeros(10))["shoulder"]
    arm = float(model.subject.upper_arm + model.subject.forearm)
    k = min(NEIGHBOURS, rel.shape[0])
    _, idx = cKDTree(rel).query((position - s0) / arm, k=k)
    idx = np.asarray(idx).reshape(position.shape[0], k)
    mean = rot[idx].mean(axis=1)
    if position.shape[0] > 1:
        step = float(np.median(np.diff(time)))
        mean = gaussian_filter1d(mean, SMOOTHING_S / step, axis=0, mode="nearest")
    return nearest_rotation(mean)


def lookup_people(prior: Any) -> list[Any]:
    """The :class:`~rhubm_qp.Subject` of every person (participant and arm) in the prior's
    lookup table: its training people's lengths, from which the evaluation's cold protocols
    learn their stature ratios (:func:`rhubm_qp.body.stature.learned_ratios`); empty when
    the prior has no table."""
    from rhubm_qp.body.subject import Subject
    from rhubm_qp.prior.lookup import SUBJECT_FIELDS

    table = getattr(prior, "lookup", None)
    if table is None or not table.subjects:
        return []
    return [Subject(**dict(zip(SUBJECT_FIELDS, v, strict=True))) for v in table.subjects]


__all__ = ["NEIGHBOURS", "SMOOTHING_S", "lookup_orientation", "lookup_people", "nearest_rotation"]
