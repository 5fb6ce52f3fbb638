"""The model's base frame in a trial, the measured torso angles, and the fit's targets.

**Base frame (per trial).** The model's base is the lumbar base, fixed in the pelvis; no marker
tracks the pelvis in the UE ADL set, and participants sit down afresh between trials (the
sternum of ADL003 starts up to 19 cm away from where it was in the static trial). So each trial
gets its own base frame, fixed over the trial, from its first :data:`REFERENCE_FRAMES` frames
with a tracked thorax (hands at the start position):

* y: the vertical found in the static trial (:mod:`~rhubm_qp.datasets.mocap.calibration`), so
  that the model's gravity (-y) is the lab's;
* z: the horizontal part of the line from the contralateral to the ipsilateral acromion
  cluster (the participant's right for the right arm), x = y x z (forward);
* origin: where the model's lumbar base must be for its shoulder (torso joints at the reference
  angles, i.e. zero) to sit on the measured GH centre, averaged over the reference frames.

**Torso angles (measured).** The trunk is taken as upright at the trial's start; the torso
joints measure how the thorax cluster (sternum + contralateral acromion cluster: the markers the
moving arm does not carry; its shape the trial's own, :mod:`~rhubm_qp.datasets.mocap.thorax`) turns
from there, expressed in the base frame and read in the model's torso sequence
``Rx(q1) Rz(-q2) Ry(q3)``. (The static trial cannot give an absolute trunk tilt:
the contralateral acromion cluster moves with that arm's calibration pose, which would show as a
trunk tilt of up to 40 degrees.) These angles are the *prior* of the fit's torso joints; the fit
lets the torso deviate to carry the shoulder toward the girdle-displaced GH centre
(:mod:`~rhubm_qp.datasets.mocap.fit`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.conventions import torso_rotation_matrix
from rhubm_qp.body.conventions import xzy_angles as _xzy_angles
from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.exceptions import ClusterTrackingError

from .calibration import Calibration
from .segments import SegmentKinematics
from .targets import FitTargets

Array = NDArray[np.float64]

#: Frames at the start of a trial that define its base frame and the torso's zero.
REFERENCE_FRAMES = 20


@dataclass(frozen=True)
class BaseFrame:
    """The model's base frame in a trial's lab frame.

    Attributes:
        rotation: (3, 3) columns x, y, z of the base frame in lab coordinates.
        origin: (3,) lumbar-base position [m].
        reference: Indices of the frames that defined it.
    """

    rotation: Array
    origin: Array
    reference: NDArray[np.int64]

    def points(self, p: Array) -> Array:
        """Lab points (..., 3) [m] in base coordinates."""
        return (np.asarray(p) - self.origin) @ self.rotation

    def rotations(self, r: Array) -> Array:
        """Lab orientations (..., 3, 3) in base coordinates."""
        return self.rotation.T @ np.asarray(r)

    def transform(self) -> Array:
        """(4, 4) pose of the base frame in the lab."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.origin
        return out


def mean_rotation(rotations: Array) -> Array:
    """Chordal mean of rotations (K, 3, 3): the nearest rotation to their average."""
    u, _, vt = np.linalg.svd(np.mean(rotations, axis=0))
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def torso_angles(rotation_in_base: Array) -> Array:
    """Torso angles q1..q3 [rad], (N, 3), of orientations ``Rx(q1) Rz(-q2) Ry(q3)``."""
    a, b, c = _xzy_angles(rotation_in_base)
    return np.column_stack([a, -b, c])


def trial_base(
    kinematics: SegmentKinematics, calibration: Calibration, model: UpperBodyModel
) -> tuple[BaseFrame, Array]:
    """The trial's base frame and the measured torso angles (N, 3) [rad] (module docstring).

    Raises:
        ClusterTrackingError: No frame where the thorax and the acromion cluster are both
            tracked; names the movement trial and the cluster at fault.
    """
    rot_t = kinematics.rotations["thorax"]
    pts = kinematics.points
    ok = (
        np.all(np.isfinite(rot_t), axis=(1, 2))
        & np.all(np.isfinite(pts["acromion"]), axis=1)
        & np.all(np.isfinite(pts["shoulder"]), axis=1)
    )
    idx = np.flatnonzero(ok)[:REFERENCE_FRAMES]
    if idx.size == 0:
        raise untracked_error(kinematics, ("thorax", "acromion"), "place the model's base frame")
    up = calibration.up
    lateral = np.mean(pts["acromion"][idx] - pts["contralateral_acromion"][idx], axis=0)
    lateral -= (lateral @ up) * up
    lateral /= np.linalg.norm(lateral)
    rotation = np.column_stack([np.cross(up, lateral), up, lateral])
    # Thorax cluster rotation since the reference, expressed in the base frame.
    cluster = rot_t @ calibration.rotations["thorax"].T
    start = mean_rotation(cluster[idx])
    rel = rotation.T @ cluster @ start.T @ rotation
    q_torso = torso_angles(rel)
    shoulder0 = model.landmarks(np.zeros(10))["shoulder"]
    q_ref = np.zeros((idx.size, 10))
    q_ref[:, :3] = q_torso[idx]
    offset = rotation @ (torso_rotation_matrix(q_ref) @ shoulder0).T  # (3, K)
    origin = np.mean(pts["shoulder"][idx] - offset.T, axis=0)
    return BaseFrame(rotation=rotation, origin=origin, reference=idx), q_torso


def untracked_error(
    kinematics: SegmentKinematics, clusters: tuple[str, ...], purpose: str
) -> ClusterTrackingError:
    """The error for clusters never tracked together: names the trial, the cluster with the
    fewest tracked frames, and why its frames are flagged."""
    counts = {c: int(np.count_nonzero(kinematics.valid[c])) for c in clusters}
    worst = min(counts, key=lambda c: counts[c])
    quality = kinematics.quality[worst]
    n = kinematics.n_frames
    why = "; ".join(quality.describe(worst, named=False)) or "no frame has a pose"
    others = ", ".join(f"{c} {k}" for c, k in counts.items() if c != worst)
    return ClusterTrackingError(
        kinematics.source,
        worst,
        f"cannot {purpose}: the {worst} cluster ({', '.join(quality.markers)}) is tracked in "
        f"{counts[worst]} of {n} frames"
        + (f" (tracked frames of the others: {others}; none shared)" if counts[worst] else "")
        + f": {why}",
    )


def fit_targets(kinematics: SegmentKinematics, base: BaseFrame, q_torso: Array) -> FitTargets:
    """The measured joint centres and frames in base coordinates, for :func:`fit_model`."""
    pts = kinematics.points
    rots = kinematics.rotations
    return FitTargets(
        shoulder=base.points(pts["shoulder"]),
        elbow=base.points(pts["elbow"]),
        wrist=base.points(pts["wrist"]),
        rotations={k: base.rotations(rots[k]) for k in ("humerus", "forearm", "hand")},
        torso=np.asarray(q_torso, dtype=float),
    )
