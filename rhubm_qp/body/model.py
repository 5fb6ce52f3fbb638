"""The subject-specific 10-joint upper-body model (RHUBM, dissertation section 3.3).

A serial chain of revolute joints in modified (Craig) Denavit-Hartenberg form,
``T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)``, with the joint
order and the link geometry (alpha, a, d) of Table 3.5 kept as published. What is settled here
(method.md section 1), and why:

* **Offsets and signs.** ``theta_i = offset_i + sign_i * q_i``. The offsets are chosen so that
  ``q = 0`` is the anatomical posture (upright torso, arm hanging at the side, elbow straight,
  palm forward, wrist straight), and the signs so that each positive angle is the anatomical
  motion named below. (Table 3.5's offsets read literally put the arm out sideways with the hand
  at right angles to the forearm.)
* **Base frame.** The model's base frame is at the lumbar base (pelvis/torso) with ISB axes:
  x forward, y up, z to the right. A constant rotation maps it to DH frame 0.
* **Hand offset.** Table 3.5 has no row for D4; putting it along frame 10's z axis places the
  palm *on* the wrist-deviation axis, so that joint could not move the hand. The palm centre is
  placed D4 along the forearm's long axis instead (distal, continuing the forearm at the
  neutral wrist), and the hand frame is oriented like the base frame in the anatomical
  posture (ISB hand frame: x palmar, y proximal, z lateral/thumb side).

Joints (chain order), their zero and positive direction, and the axis in the anatomical
posture (base frame):

====  ==============================  ===========================================  =======
 #    name                            positive direction (zero: anatomical pose)   axis
====  ==============================  ===========================================  =======
 1    torso_lateral_flexion           bending to the right                         +x
 2    torso_flexion                   bending forward                              -z
 3    torso_rotation                  turning the chest to the left                +y
 4    shoulder_horizontal_flexion     plane of elevation toward the front          +y
                                      (0: frontal/abduction plane, 90: sagittal)
 5    shoulder_abduction              elevation of the humerus from hanging        -x (*)
 6    shoulder_rotation               internal (medial) rotation of the humerus    +y
 7    elbow_flexion                   flexion (0: straight)                        +z
 8    forearm_pronation               pronation (0: palm forward, supinated)       +y
 9    wrist_flexion                   palmar flexion                               +z
 10   wrist_deviation                 ulnar deviation                              +x
====  ==============================  ===========================================  =======

(*) at plane of elevation 0. Shoulder joints 4-6 are the ISB humerus-to-thorax Y-X-Y sequence
(Wu et al. 2005): ``R = Ry(q4) Rx(-q5) Ry(q6)``; the torso is ``Rx(q1) Rz(-q2) Ry(q3)``; elbow
``Rz(q7)``, pronation ``Ry(q8)``, wrist ``Rz(q9) Rx(q10)``, each relative to the proximal
segment's anatomical frame (frames that all coincide with the base frame at ``q = 0``).

Singular postures (inherent to the chain, not mended): at zero elevation (arm hanging) joints 4
and 6 share the vertical axis (the Y-X-Y gimbal lock); with the elbow straight, joints 6 and 8
share the arm's long axis. The anatomical posture ``q = 0`` has both.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.geometry import (
    DH_ALPHA_DEG,
    DH_OFFSET_DEG,
    DH_SIGN,
    ROTATION_BASE_TO_DH0,
    ChainGeometry,
)
from rhubm_qp.body.joint_ranges import JointRanges, default_ranges
from rhubm_qp.body.joints import JOINT_NAMES, LANDMARK_FRAME, SEGMENT_FRAME
from rhubm_qp.body.kinematics import PostureKinematics, dh_frames, hand_jacobian
from rhubm_qp.body.subject import Subject, link_weights
from rhubm_qp.body.validation import as_configuration
from rhubm_qp.exceptions import InvalidSubjectError, JointLimitError

Array = NDArray[np.float64]

#: The DH constants live in :mod:`rhubm_qp.body.geometry` (re-exported here).
__all__ = [
    "DH_ALPHA_DEG",
    "DH_OFFSET_DEG",
    "DH_SIGN",
    "JOINT_NAMES",
    "LANDMARKS",
    "ROTATION_BASE_TO_DH0",
    "UpperBodyModel",
]

LANDMARKS = ("shoulder", "elbow", "wrist", "hand")


class UpperBodyModel:
    """RHUBM: the 10-joint right-arm chain of a subject.

    Args:
        subject: The person (lengths and masses).
        limits: Joint limits: a :class:`~rhubm_qp.body.joint_ranges.JointRanges`, a pair
            ``(lower, upper)`` [rad], or None for the dissertation's Table 3.8 averages.

    All kinematic methods take ``q`` of shape (10,) or (N, 10) [rad] and return arrays with a
    leading N for batches, computed without a Python loop over frames.
    """

    joint_names: tuple[str, ...] = JOINT_NAMES

    def __init__(
        self, subject: Subject, limits: JointRanges | tuple[Any, Any] | None = None
    ) -> None:
        if not isinstance(subject, Subject):
            raise InvalidSubjectError(
                "subject",
                f"expected a rhubm_qp.Subject (e.g. Subject(height=1.75, mass=70)), got "
                f"{type(subject).__name__}",
            )
        self.subject = subject
        if limits is None:
            limits = default_ranges()
        elif not isinstance(limits, JointRanges):
            try:
                lower, upper = (np.asarray(v, float) for v in limits)
            except (TypeError, ValueError):
                raise JointLimitError(
                    f"limits: expected a JointRanges or a pair (lower, upper) of 10 angles "
                    f"[rad] each, got {type(limits).__name__}"
                ) from None
            limits = JointRanges(lower, upper)
        self.ranges: JointRanges = limits
        self._link_weights: tuple[Subject, Array] | None = None
        #: The chain's constant geometry (:class:`~rhubm_qp.body.geometry.ChainGeometry`), read by
        #: the kinematics, the inertials and the MJCF.
        self.geometry: ChainGeometry = ChainGeometry.from_subject(subject)

    # ---------------------------------------------------------------- geometry
    @property
    def alpha(self) -> Array:
        """DH twist angles alpha_{i-1} [rad] (10,) (read-only; ``geometry.alpha``)."""
        return self.geometry.alpha

    @property
    def a(self) -> Array:
        """DH link lengths a_{i-1} [m] (10,) (read-only; ``geometry.a``)."""
        return self.geometry.a

    @property
    def d(self) -> Array:
        """DH link offsets d_i [m] (10,) (read-only; ``geometry.d``)."""
        return self.geometry.d

    @property
    def offset(self) -> Array:
        """theta offsets [rad] (10,) (read-only; ``geometry.offset``)."""
        return self.geometry.offset

    @property
    def sign(self) -> Array:
        """Joint signs (10,): ``theta_i = offset_i + sign_i q_i`` (read-only)."""
        return self.geometry.sign

    @property
    def hand_length(self) -> float:
        """D4, wrist centre to palm centre [m]."""
        return self.geometry.hand_length

    @property
    def transform_base_to_dh0(self) -> Array:
        """DH frame 0 in the base frame (4, 4) (read-only)."""
        return self.geometry.transform_base_to_dh0

    @property
    def transform_10_to_hand(self) -> Array:
        """The hand (palm-centre) frame in DH frame 10 (4, 4) (read-only)."""
        return self.geometry.transform_10_to_hand

    # ------------------------------------------------------------------ limits
    @property
    def lower(self) -> Array:
        """Lower joint limits [rad], (10,)."""
        return self.ranges.lower.copy()

    @property
    def upper(self) -> Array:
        """Upper joint limits [rad], (10,)."""
        return self.ranges.upper.copy()

    @property
    def link_weights(self) -> Array:
        """Static link weights [kg] per joint (section 6.1.2.1), (10,) (a new array)."""
        cached = self._link_weights
        if cached is None or cached[0] is not self.subject:  # computed once per subject
            cached = self._link_weights = (self.subject, link_weights(self.subject))
        return cached[1].copy()

    # -------------------------------------------------------------- kinematics
    def single_kinematics(self) -> PostureKinematics:
        """A reusable single-posture kinematics object: ``hand, jacobian = kinematics(q)``.

        Preallocated and unchecked (``q`` a finite float (10,) array [rad]); it also keeps the
        DH frames, joint axes and origins of the last call for the criteria and weights. See
        :class:`rhubm_qp.body.kinematics.PostureKinematics`. Use it in loops over single postures;
        the methods below are for checked input and batches.
        """
        return PostureKinematics(self)

    def frames(self, q: Any) -> Array:
        """Poses of DH frames 0..10 and the hand in the base frame, (N, 12, 4, 4) or (12, 4, 4)."""
        arr, single = as_configuration(q)
        frames = dh_frames(self.geometry, arr)
        hand = frames[:, 10] @ self.transform_10_to_hand
        out = np.concatenate([frames, hand[:, None]], axis=1)
        return out[0] if single else out

    def hand_pose(self, q: Any) -> Array:
        """Pose of the hand (palm-centre) frame in the base frame, (4, 4) or (N, 4, 4)."""
        arr, single = as_configuration(q)
        hand = dh_frames(self.geometry, arr)[:, 10] @ self.transform_10_to_hand
        return hand[0] if single else hand

    def landmarks(self, q: Any) -> dict[str, Array]:
        """Joint centres in the base frame [m]: ``shoulder``, ``elbow``, ``wrist``, ``hand``.

        Each value is (3,) or (N, 3). ``hand`` is the palm centre.
        """
        arr, single = as_configuration(q)
        frames = dh_frames(self.geometry, arr)
        points = {name: frames[:, k, :3, 3] for name, k in LANDMARK_FRAME.items()}
        points["hand"] = (frames[:, 10] @ self.transform_10_to_hand)[:, :3, 3]
        return {k: (v[0] if single else v) for k, v in points.items()}

    def segment_rotations(self, q: Any) -> dict[str, Array]:
        """Anatomical segment orientations in the base frame, (3, 3) or (N, 3, 3).

        Keys ``torso``, ``humerus``, ``ulna``, ``forearm`` (radius), ``hand``; each frame
        coincides with the base frame at ``q = 0`` (ISB axes: x forward, y up/proximal, z right).
        """
        arr, single = as_configuration(q)
        frames = dh_frames(self.geometry, arr)
        neutral = self.geometry.neutral_frames
        out = {}
        for name, k in SEGMENT_FRAME.items():
            rot = frames[:, k, :3, :3] @ neutral[k, :3, :3].T
            out[name] = rot[0] if single else rot
        return out

    def jacobian(self, q: Any) -> Array:
        """Geometric Jacobian of the hand frame in the base frame, (6, 10) or (N, 6, 10).

        Rows 0-2 map joint rates to the palm centre's linear velocity [m/s per rad/s], rows 3-5 to
        the hand's angular velocity, both in base-frame coordinates.
        """
        arr, single = as_configuration(q)
        jac = hand_jacobian(self.geometry, arr)
        return jac[0] if single else jac

    def joint_axes(self, q: Any) -> tuple[Array, Array]:
        """Joint axes (unit, positive direction) and points on them, each (N, 10, 3) or (10, 3)."""
        arr, single = as_configuration(q)
        frames = dh_frames(self.geometry, arr)
        axes = frames[:, 1:, :3, 2] * self.sign[None, :, None]
        origins = frames[:, 1:, :3, 3]
        return (axes[0], origins[0]) if single else (axes, origins)

    # ------------------------------------------------------------------ limits
    def within_limits(self, q: Any, tol: float = 0.0) -> NDArray[np.bool_]:
        """True where every joint lies in ``[lower - tol, upper + tol]``; (N,) or scalar."""
        arr, single = as_configuration(q)
        ok = np.all((arr >= self.lower - tol) & (arr <= self.upper + tol), axis=1)
        return ok[0] if single else ok

    def check_start(self, q0: Any) -> list[str]:
        """Names of joints of ``q0`` outside the limits, with their values, as messages."""
        arr, _ = as_configuration(q0, "q0")
        return self.ranges.violations(arr[0], self.joint_names)

    # -------------------------------------------------------------------- MJCF
    def mjcf(self, name: str = "rhubm", payload_mass: float = 0.0) -> str:
        """An MJCF model of the same chain, loadable by ``mujoco.MjModel.from_xml_string``.

        One hinge per joint in :attr:`joint_names` order (``qpos = q``), ranges = limits, a
        ``hand`` site at the palm centre, segment masses (Table 3.4) at Winter's centres of
        mass with inertias from his radii of gyration, gravity along -y (the base frame's up is
        +y). ``payload_mass`` [kg] adds a point mass at the palm centre.
        """
        from rhubm_qp.body.mjcf import build_mjcf

        return build_mjcf(
            self.geometry, self.ranges, self.segment_inertials(), name, payload_mass=payload_mass
        )

    def osim(self, name: str | None = None) -> str:
        """The chain as an OpenSim model: the ``.osim`` XML text (:mod:`rhubm_qp.body.osim`)."""
        from rhubm_qp.body.osim import build_osim

        return build_osim(self, name=name)

    def segment_inertials(self) -> Sequence[tuple[int, float, Array, Array]]:
        """(DH body index, mass [kg], COM in that body frame [m], diag inertia [kg m^2]) per
        segment (torso, upper arm, forearm, hand): see :mod:`rhubm_qp.body.inertials`."""
        from rhubm_qp.body.inertials import segment_inertials

        return segment_inertials(self.geometry, self.subject)

    def __repr__(self) -> str:
        s = self.subject
        return (
            f"UpperBodyModel(subject={s.name or 'unnamed'}, height={s.height:.3f} m, "
            f"mass={s.mass:.1f} kg)"
        )
