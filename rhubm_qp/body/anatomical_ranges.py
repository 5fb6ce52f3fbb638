"""Anatomically sane joint limits: published ranges of motion in the model's convention.

The dissertation's Table 3.8 (:func:`rhubm_qp.body.joint_ranges.default_ranges`) stays the limits of
the baselines (LN, WLN, WLN_CWM and their QP twins). Read against the clinical literature,
several of its entries are not ranges a person has: its wrist flexion (max 154.8 deg, a typo:
its own ROM column says 124.8) lets the wrist fold far past any hand; its elbow (140) and
pronation (179) maxima lie inside what the shipped comb-hair trials reach (148.5, 187), which
is where WLN_CWM stalls; its wrist deviation (-10..25) excludes 15-22 % of the measured frames;
and its shoulder-rotation box on q6 alone cannot state the humeral axial rotation, which is
``q4 + q6`` in the ISB Y-X-Y sequence. :func:`anatomical_ranges` is the reviewed table (used by
``qp_human``), :data:`AXIAL_ROTATION_DEG` the linear limit on ``q4 + q6``
(:func:`rhubm_qp.limits.axial_rotation_limit`).

Sources (cited per joint below):

* **AAOS**: American Academy of Orthopaedic Surgeons, *Joint Motion: Method of Measuring and
  Recording* (1965), as tabulated in Norkin & White, *Measurement of Joint Motion: A Guide to
  Goniometry*, Table A.1, beside Boone & Azen 1979 (J Bone Joint Surg Am 61:756, 109 males),
  Green & Wolf, Walker et al. and Macedo & Magee;
* **Gates 2016**: Gates DH, Walters LS, Cowley J, Wilken JM, Resnik L, *Range of motion
  requirements for upper-limb activities of daily living*, Am J Occup Ther 70(1), 2016
  (humeral plane -65/0/105, elevation 0-108, humeral rotation -55/0/79, elbow 0-121, forearm
  -53/0/13, wrist flexion-extension -40/0/38, deviation -28/0/38; trunk 23 lean, 32 axial
  rotation, 59 flexion-extension);
* **Zwerus 2017**: Zwerus EL et al., *Normative values and affecting factors for the elbow
  range of motion*, Shoulder & Elbow 11(3), 2017 (active flexion 146, extension -2, pronation
  80, supination 87);
* **Namdari 2012**: Namdari S et al., *Defining functional shoulder range of motion for
  activities of daily living*, J Shoulder Elbow Surg 21:1177, 2012 (cross-body adduction
  116 +- 9 deg);
* **Troke 2005**: Troke M et al., *A normative database of lumbar spine ranges of motion*,
  Manual Therapy 10:198, 2005 (lateral flexion 28 to 14 deg per side with age).

=============================  ============  ==========  =========================================
joint (model convention)       Table 3.8     anatomical  why / source
=============================  ============  ==========  =========================================
torso_lateral_flexion (+right)  -45.2..39.2  -35..35     AAOS thoracolumbar lateral flexion 35 per
                                                         side; Gates ADL lean 23; Troke 28-14
torso_flexion (+forward)        -26.2..76.2  -25..80     AAOS thoracolumbar flexion 80, extension
                                                         25 (Table 3.8 already agrees)
torso_rotation (+chest left)    -73.3..73.3  -45..45     AAOS thoracolumbar rotation 45; Gates ADL
                                                         32 (the table's entry is a wrapped
                                                         outlier, st.d. 194)
shoulder_horizontal_flexion     -74.5..120   -90..135    shoulder extension (AAOS 60) lies in the
(plane of elevation; 0 frontal,                          plane -90, which Table 3.8 excludes;
90 sagittal)                                             cross-body adduction to about 135
                                                         (Namdari ADL 116 +- 9, Gates ADL 105)
shoulder_abduction (elevation;  5..150       0..180      AAOS flexion/abduction 180; Boone & Azen
0 hanging)                                               167/184; the hanging arm (0) inside
shoulder_rotation (+internal)   -174.9..129.4 -230..160  a box that never binds: the limit is the
                                                         linear one on q4 + q6 below
q4 + q6 (humeral axial          (none)       -90..70     R = Ry(q4) Rx(-q5) Ry(q6) = [elevation
rotation from the hanging-arm                            about Ry(q4) x] Ry(q4 + q6): q4 + q6 is
neutral, forearm forward)                                the axial rotation. AAOS external 90 /
                                                         internal 70; Boone & Azen 104/69; Gates
                                                         ADL -55..79
elbow_flexion                   15..140      -5..150     AAOS 0-150; Boone & Azen 143; Zwerus 146
                                                         flexion, -2 hyperextension
forearm_pronation (0 = palm     -60..179     -10..190    AAOS pronation/supination 80/80 ->
forward, supinated; 90 = neutral)                        10..170; Boone & Azen 76/82; Macedo &
                                                         Magee 92/96 -> about -6..182; widened to
                                                         190 to cover the measured 187 (ADL001's
                                                         right forearm reads >= 180 in every
                                                         trial, a participant-specific offset)
wrist_flexion (+palmar)         -70..154.8   -70..80     AAOS flexion 80, extension 70
wrist_deviation (+ulnar)        -10..25      -30..40     AAOS radial 20 / ulnar 30; Boone & Azen
                                                         22/36; Green & Wolf 25/39; Macedo &
                                                         Magee 18/41; Gates ADL needs -28..38
=============================  ============  ==========  =========================================

Every entry but torso flexion changes. On the shipped trials (both arms, 69,180 frames) the
measured angles lie outside Table 3.8 on 12,616 frames and outside these limits on 466 (all of
them wrist radial deviation below -30 deg, 457 of them left arms, whose deviation the marker
pipeline measures with outliers to -43 deg), and outside the axial limit on none (q4 + q6
measured -64.5..63.0 deg).
"""

from __future__ import annotations

import numpy as np

from rhubm_qp.body.joint_ranges import JointRanges
from rhubm_qp.body.joints import JOINT_NAMES

#: The anatomical limits [deg] (lower, upper) per joint, in :data:`rhubm_qp.body.joints.JOINT_NAMES`
#: order (module docstring).
ANATOMICAL_RANGES_DEG: dict[str, tuple[float, float]] = {
    "torso_lateral_flexion": (-35.0, 35.0),
    "torso_flexion": (-25.0, 80.0),
    "torso_rotation": (-45.0, 45.0),
    "shoulder_horizontal_flexion": (-90.0, 135.0),
    "shoulder_abduction": (0.0, 180.0),
    "shoulder_rotation": (-230.0, 160.0),
    "elbow_flexion": (-5.0, 150.0),
    "forearm_pronation": (-10.0, 190.0),
    "wrist_flexion": (-70.0, 80.0),
    "wrist_deviation": (-30.0, 40.0),
}

#: The humeral axial rotation ``q4 + q6`` [deg] (lower, upper): AAOS external 90, internal 70.
AXIAL_ROTATION_DEG: tuple[float, float] = (-90.0, 70.0)
#: The joints whose sum is the humeral axial rotation (0-based: shoulder plane, rotation).
AXIAL_ROTATION_JOINTS: tuple[int, int] = (3, 5)


def anatomical_ranges() -> JointRanges:
    """The anatomical joint limits of the module docstring (source ``"anatomical"``)."""
    lower = [ANATOMICAL_RANGES_DEG[name][0] for name in JOINT_NAMES]
    upper = [ANATOMICAL_RANGES_DEG[name][1] for name in JOINT_NAMES]
    return JointRanges.from_degrees(lower, upper, "anatomical")


def axial_rotation(q: np.ndarray) -> np.ndarray:
    """The humeral axial rotation ``q4 + q6`` [rad] of postures (..., 10) [rad]."""
    q = np.asarray(q, dtype=float)
    return q[..., AXIAL_ROTATION_JOINTS[0]] + q[..., AXIAL_ROTATION_JOINTS[1]]


__all__ = [
    "ANATOMICAL_RANGES_DEG",
    "AXIAL_ROTATION_DEG",
    "AXIAL_ROTATION_JOINTS",
    "anatomical_ranges",
    "axial_rotation",
]
