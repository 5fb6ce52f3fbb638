"""Per-trial measures beside the joint-angle RMS: the convention-free posture errors and the
motion's smoothness.

* **Elbow position error** [mm]: the RMS over the reliable frames of the distance between the
  predicted and the measured elbow centres (:func:`rhubm_qp.body.swivel.elbow_error`).
* **Swivel-angle error** [deg]: the RMS of the rotation of the predicted arm plane about the
  measured shoulder-wrist axis (:func:`rhubm_qp.body.swivel.swivel_error`; Kim and Rosen's
  redundancy parameter). Neither depends on the joint-angle convention, and neither blows up
  at the shoulder's hanging-arm singularity; the swivel is undefined (left out) on the frames
  where the arm is straight.
* **Wrist position error** [mm]: the RMS of the distance between the predicted and the
  measured wrist centres (the hand task holds the palm, so this is what the hand's
  orientation error leaves at the wrist).
* **Segment orientation errors** [deg]: per segment (humerus, forearm, hand), the RMS over the
  reliable frames of the geodesic angle between its measured and predicted orientations
  *relative to the thorax*: the angle of ``R_meas^T R_pred`` with ``R = R_torso^T R_segment``
  (:meth:`~rhubm_qp.body.model.UpperBodyModel.segment_rotations`; the forearm is the radius
  frame, so it carries the pronation). Relative to the thorax, so that a torso error is not
  counted again in every arm segment; a rotation angle, so that it depends on no angle
  sequence and is defined at the hanging-arm singularity, where the Y-X-Y shoulder angles are
  not (two angle sets 180 deg apart in two angles are the same posture and score 0 here).
* **Largest per-frame joint change** [deg]: per frame, the largest ``|q_k - q_{k-1}|`` over the
  joints; per trial its maximum, the joint and frame.
* **Speed ratio**: per frame, the largest ``|q_k - q_{k-1}| / (v_j dt)`` over the joints, with
  ``v`` the method's own velocity limits (``qp_human``'s) or the human limits of
  :mod:`rhubm_qp.body.joint_speeds` for the others; above 1 a joint moved faster than that limit.
* **Rajagopal clamping error** [deg]: per frame, how far the hand's orientation and the
  forearm's direction (elbow to wrist) move when the posture is played on ``Rajagopal2016.osim``
  from the report's ``.mot``: the written coordinates
  (:func:`rhubm_qp.body.conventions.to_opensim_array`, in range where an equivalent exists)
  clamped onto the model's ranges and the locked wrist at 0
  (:func:`rhubm_qp.body.rajagopal.as_shown`), read back through the same coordinate
  definitions (:func:`rhubm_qp.body.conventions.from_opensim`: Rajagopal's Z-X-Y torso and
  shoulder sequences, its elbow, pronation and wrist axes as one-to-one joints) onto the
  trial's chain. It is the error of the clamping and the locked wrist alone; the two models'
  different elbow and pronation axes add to it (docs, *OpenSim and MuJoCo*).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joint_speeds import human_speed_limits

Array = NDArray[np.float64]

#: Slack on the speed ratio (rounding of a step the limit bounds exactly).
SPEED_RATIO_TOL = 1e-6


class KinematicsMemo:
    """A model's batched kinematics for the measures of one trial, each distinct posture array
    computed once: the measures of every method ask for the measured postures' landmarks and
    segment orientations again, and several measures ask for the same tracked postures
    (about 11 batched forward kinematics per method before, 3-4 now).

    It answers :meth:`landmarks`, :meth:`hand_pose` and :meth:`segment_rotations` of (N, 10)
    arrays as the model does (the same operations on the same DH frames of
    :meth:`UpperBodyModel.frames <rhubm_qp.body.model.UpperBodyModel.frames>`, so the same
    bits), fresh arrays each time (a caller may write into them), and passes anything else
    to the model. An array is remembered by its exact bytes (shape and values), the last
    :attr:`size` used (4: a method's measures ask for the measured, the tracked, the tracked
    finite and the Rajagopal-shown postures; the measured stay, used by every method), about
    6 kB per frame of the trial.
    """

    def __init__(self, model: Any, size: int = 4) -> None:
        self.model = model
        self.size = size
        self._memo: dict[tuple[tuple[int, ...], bytes], Array] = {}

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)

    def _frames(self, q: Any) -> Array:
        arr = np.ascontiguousarray(q, dtype=float)
        if arr.ndim != 2:
            raise ValueError(f"KinematicsMemo: expected postures (N, 10), got shape {arr.shape}")
        key = (arr.shape, arr.tobytes())
        frames = self._memo.pop(key, None)
        if frames is None:
            frames = self.model.frames(arr)  # (N, 12, 4, 4): DH frames 0..10 and the hand
        self._memo[key] = frames  # the newest last
        while len(self._memo) > self.size:
            del self._memo[next(iter(self._memo))]
        return frames

    def landmarks(self, q: Any) -> dict[str, Array]:
        from rhubm_qp.body.joints import LANDMARK_FRAME

        frames = self._frames(q)
        points = {name: frames[:, k, :3, 3].copy() for name, k in LANDMARK_FRAME.items()}
        points["hand"] = frames[:, 11, :3, 3].copy()
        return points

    def hand_pose(self, q: Any) -> Array:
        return self._frames(q)[:, 11].copy()

    def segment_rotations(self, q: Any) -> dict[str, Array]:
        from rhubm_qp.body.joints import SEGMENT_FRAME

        frames = self._frames(q)
        neutral = self.model.geometry.neutral_frames
        return {
            name: frames[:, k, :3, :3] @ neutral[k, :3, :3].T for name, k in SEGMENT_FRAME.items()
        }


def rajagopal_clamp_errors(model: Any, q: Array) -> tuple[Array, Array]:
    """Per frame (N,): the hand-orientation and forearm-direction errors [deg] that
    ``Rajagopal2016.osim``'s clamping and locked wrist cause (module docstring); NaN where ``q``
    is not finite."""
    from rhubm_qp.body.conventions import OPENSIM_NAMES, from_opensim, to_opensim_array
    from rhubm_qp.body.rajagopal import as_shown

    arr = np.atleast_2d(np.asarray(q, dtype=float))
    hand = np.full(arr.shape[0], np.nan)
    forearm = np.full(arr.shape[0], np.nan)
    ok = np.all(np.isfinite(arr), axis=1)
    if not ok.any():
        return hand, forearm
    written = to_opensim_array(arr[ok])
    shown = from_opensim(as_shown(written, OPENSIM_NAMES))
    r_a = model.hand_pose(arr[ok])[:, :3, :3]
    r_b = model.hand_pose(shown)[:, :3, :3]
    cos = (np.einsum("nij,nij->n", r_a, r_b) - 1.0) / 2.0  # trace(R_a^T R_b) = 1 + 2 cos
    hand[ok] = np.rad2deg(np.arccos(np.clip(cos, -1.0, 1.0)))
    a, b = model.landmarks(arr[ok]), model.landmarks(shown)
    u = a["wrist"] - a["elbow"]
    v = b["wrist"] - b["elbow"]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    forearm[ok] = np.rad2deg(np.arccos(np.clip(np.sum(u * v, axis=1), -1.0, 1.0)))
    return hand, forearm


def median_and_max(values: Array) -> tuple[float, float]:
    """(median, max) of the finite values, NaN for none."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return (float(np.median(v)), float(np.max(v))) if v.size else (math.nan, math.nan)


def posture_errors(model: Any, q_sim: Array, q_meas: Array, valid: Any) -> tuple[float, float]:
    """``(elbow RMS [mm], swivel RMS [deg])`` over the frames ``valid`` where both postures are
    finite (NaN where there are none)."""
    from rhubm_qp.body.swivel import arm_landmarks, elbow_error, swivel_error

    keep = np.asarray(valid, bool) & np.all(np.isfinite(q_sim), axis=1)
    if not keep.any():
        return math.nan, math.nan
    measured = arm_landmarks(model, q_meas[keep])
    predicted = arm_landmarks(model, q_sim[keep])
    elbow = elbow_error(measured[1], predicted[1])
    swivel = swivel_error(measured, predicted)
    swivel = swivel[np.isfinite(swivel)]
    elbow_mm = float(np.sqrt(np.mean(elbow**2)) * 1e3)
    swivel_deg = float(np.rad2deg(np.sqrt(np.mean(swivel**2)))) if swivel.size else math.nan
    return elbow_mm, swivel_deg


#: The segments whose orientation relative to the thorax :func:`segment_errors` scores.
ORIENTATION_SEGMENTS: tuple[str, ...] = ("humerus", "forearm", "hand")


def rotation_angle(a: Array, b: Array) -> Array:
    """Geodesic angle [rad] between rotation stacks ``a`` and ``b`` (..., 3, 3): the angle of
    ``a^T b``, from the chordal distance (``|a - b|_F = 2 sqrt(2) sin(angle / 2)``, accurate
    at small angles, where the trace formula's arccos is not)."""
    chord = np.linalg.norm(np.asarray(a) - np.asarray(b), axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(chord / (2.0 * math.sqrt(2.0)), 0.0, 1.0))


def relative_orientations(model: Any, q: Array) -> dict[str, Array]:
    """Orientations (N, 3, 3) of :data:`ORIENTATION_SEGMENTS` relative to the thorax
    (``R_torso^T R_segment``) for postures ``q`` (N, 10)."""
    rot = model.segment_rotations(np.atleast_2d(np.asarray(q, dtype=float)))
    torso_t = np.swapaxes(rot["torso"], -1, -2)
    return {name: torso_t @ rot[name] for name in ORIENTATION_SEGMENTS}


def segment_errors(model: Any, q_sim: Array, q_meas: Array, valid: Any) -> dict[str, float]:
    """``wrist_rms_mm`` and ``<segment>_orientation_deg`` of :data:`ORIENTATION_SEGMENTS`
    (module docstring): RMS over the frames ``valid`` where both postures are finite (NaN
    where there are none), vectorised over the frames."""
    keep = (
        np.asarray(valid, bool)
        & np.all(np.isfinite(q_sim), axis=1)
        & np.all(np.isfinite(q_meas), axis=1)
    )
    names = ["wrist_rms_mm", *(f"{s}_orientation_deg" for s in ORIENTATION_SEGMENTS)]
    if not keep.any():
        return dict.fromkeys(names, math.nan)
    a, b = np.asarray(q_meas, float)[keep], np.asarray(q_sim, float)[keep]
    wrist = np.linalg.norm(model.landmarks(b)["wrist"] - model.landmarks(a)["wrist"], axis=1)
    out = {"wrist_rms_mm": float(np.sqrt(np.mean(wrist**2)) * 1e3)}
    ra, rb = relative_orientations(model, a), relative_orientations(model, b)
    for name in ORIENTATION_SEGMENTS:
        angle = rotation_angle(ra[name], rb[name])
        out[f"{name}_orientation_deg"] = float(np.rad2deg(np.sqrt(np.mean(angle**2))))
    return out


def joint_changes(q: Array, time: Array, limits: Array | None = None) -> tuple[Array, Array]:
    """Per frame (N,): the largest joint change from the previous frame [deg], and the largest
    speed ratio (module docstring; NaN at the first frame and where ``q`` is NaN).

    Args:
        q: Postures (N, 10) [rad] (NaN before the tracked part).
        time: Times (N,) [s].
        limits: Velocity limits [rad/s] (10,), or None (the human limits).
    """
    n = q.shape[0]
    change = np.full(n, np.nan)
    ratio = np.full(n, np.nan)
    if n < 2:
        return change, ratio
    v = human_speed_limits() if limits is None else np.asarray(limits, dtype=float)
    step = np.abs(np.diff(q, axis=0))
    dt = np.diff(np.asarray(time, dtype=float))
    ok = np.all(np.isfinite(step), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        change[1:][ok] = np.rad2deg(step[ok].max(axis=1))
        ratio[1:][ok] = (step[ok] / (v * dt[ok, None])).max(axis=1)
    return change, ratio


def largest_change(q: Array) -> tuple[float, int, int]:
    """``(change [deg], joint, frame)`` of the largest per-frame joint change (NaN, -1, -1 if
    there is none)."""
    step = np.abs(np.diff(q, axis=0))
    if step.size == 0 or not np.isfinite(step).any():
        return math.nan, -1, -1
    flat = int(np.nanargmax(step))
    frame, joint = divmod(flat, q.shape[1])
    return float(np.rad2deg(step.flat[flat])), joint, frame + 1


def over_speed(ratio: Array) -> int:
    """Frames with a speed ratio above 1 (beyond :data:`SPEED_RATIO_TOL`)."""
    return int(np.count_nonzero(np.nan_to_num(ratio, nan=0.0) > 1.0 + SPEED_RATIO_TOL))


__all__ = [
    "ORIENTATION_SEGMENTS",
    "SPEED_RATIO_TOL",
    "KinematicsMemo",
    "joint_changes",
    "largest_change",
    "over_speed",
    "posture_errors",
    "relative_orientations",
    "rotation_angle",
    "segment_errors",
]
