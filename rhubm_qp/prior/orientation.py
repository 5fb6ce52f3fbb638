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

#: Training frames averaged per frame.
NEIGHBOURS = 15
#: Standard deviation of the Gaussian smoothing of the estimate over time [s].
SMOOTHING_S = 0.1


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


def lookup_orientation(prior: Any, model: Any, position: Array, time: Array) -> Array | None:
    """Estimated hand rotations (N, 3, 3) for palm positions (N, 3) [m] at times (N,) [s]
    (module docstring), or None when the prior has no lookup table with the people's lengths."""
    from scipy.ndimage import gaussian_filter1d
    from scipy.spatial import cKDTree

    table = getattr(prior, "lookup", None)
    if table is None or not table.subjects:
        return None
    rel, rot = _table_frames(table)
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
