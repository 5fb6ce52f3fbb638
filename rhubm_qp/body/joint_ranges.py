"""Joint limits: the dissertation's Table 3.8 averages, or a subject's own range of motion.

(``rhubm_qp.limits`` is the QP-constraint subpackage; this module holds the limit *data*.)

Default limits, derived from Table 3.8 (average max/min over 8 subjects, in the dissertation's
"MATLAB" space) through :mod:`rhubm_qp.body.conventions`, joint by joint:

=============================  =================  ==============================================
joint                          default [deg]      from Table 3.8
=============================  =================  ==============================================
torso_lateral_flexion          -45.2 .. 39.2      50.8..135.2 via M = 90 - bending
torso_flexion                  -26.2 .. 76.2      13.8..116.2 via M = 90 + extension, flexion = -ext
torso_rotation                 -73.3 .. 73.3      **outlier**: max 341.1 (st.d. 194) is a wrapped
                                                  angle; we take the published mean ROM 146.7
                                                  centred on upright
shoulder_horizontal_flexion    -74.5 .. 120.0     -74.5..120.0 (M = J4, the table's "horizontal
                                                  flexion/extension")
shoulder_abduction             5.0 .. 150.0       -150..-5 via M = arm_add (abduction = -M)
shoulder_rotation              -174.9 .. 129.4    **outlier** like torso rotation (max 269.9,
                                                  st.d. 160): the mean ROM 109.8 taken about the
                                                  "forearm forward" neutral, which in the ISB Y-X-Y
                                                  sequence is q6 = -q4, over the plane range above
elbow_flexion                  15.0 .. 140.0      40..165 via M = 180 - J7
forearm_pronation              -60.0 .. 179.0     -89..150 via M = 90 - J8
wrist_flexion                  -70.0 .. 154.8     -64.8..160 via M = 90 - J9 (the max looks like a
                                                  typo of 60 -- max-min 224.8 vs ROM 124.8 -- but
                                                  the table's value is kept)
wrist_deviation                -10.0 .. 25.0      170..205 via M = 180 + J10 (radial 10, ulnar 25)
=============================  =================  ==============================================

The torso and shoulder conversions read a per-coordinate box as a box in the model's own
sequence (a first-order reading: the two sequences agree to first order about the anatomical
posture for the torso; for the shoulder the table's names are taken at their word).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import JOINT_NAMES, NUM_JOINTS
from rhubm_qp.body.validation import check_degrees_free
from rhubm_qp.exceptions import JointLimitError

Array = NDArray[np.float64]

#: Table 3.8 averages [deg] in the dissertation's "MATLAB" space: (min, max) per joint.
TABLE_3_8_MATLAB_DEG: tuple[tuple[float, float], ...] = (
    (50.8212, 135.1712),
    (13.7721, 116.2121),
    (-75.6400, 341.0512),
    (-74.4600, 120.0010),
    (-150.000, -5.0000),
    (-89.9100, 269.9102),
    (40.0000, 165.0000),
    (-89.0000, 150.0000),
    (-64.7900, 160.0021),
    (170.0000, 205.0001),
)
#: Table 3.8 mean range of motion [deg] (the column used for the two outliers).
TABLE_3_8_ROM_DEG: tuple[float, ...] = (
    84.35,
    102.44,
    146.69,
    194.46,
    145.0,
    109.8,
    125.0,
    179.0,
    124.79,
    35.0,
)


@dataclass(frozen=True)
class JointRanges:
    """Lower and upper joint limits [rad], each (10,), with ``lower < upper``.

    Attributes:
        lower: Lower limits [rad].
        upper: Upper limits [rad].
        source: Where they came from (``"table-3.8"``, ``"trials"``, ``"user"``).
    """

    lower: Array
    upper: Array
    source: str = "user"

    def __post_init__(self) -> None:
        lower = np.asarray(self.lower, dtype=float).reshape(-1)
        upper = np.asarray(self.upper, dtype=float).reshape(-1)
        if lower.shape != (NUM_JOINTS,) or upper.shape != (NUM_JOINTS,):
            raise JointLimitError(
                f"limits need 10 values each, got {lower.shape} and {upper.shape}"
            )
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise JointLimitError("limits must be finite")
        check_degrees_free(np.concatenate([lower, upper]), "limits", JointLimitError)
        bad = np.nonzero(lower >= upper)[0]
        if bad.size:
            names = ", ".join(
                f"{JOINT_NAMES[i]} ({np.rad2deg(lower[i]):.1f} >= {np.rad2deg(upper[i]):.1f} deg)"
                for i in bad
            )
            raise JointLimitError(f"lower limit not below upper limit for: {names}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    @property
    def middle(self) -> Array:
        """Mid-range posture [rad]."""
        return 0.5 * (self.lower + self.upper)

    def violations(self, q: Any, names: Sequence[str], tol: float = 0.0) -> list[str]:
        """Messages naming each joint of one posture ``q`` [rad] outside the limits."""
        q = np.asarray(q, dtype=float).reshape(-1)
        out = []
        for i, name in enumerate(names):
            if q[i] < self.lower[i] - tol or q[i] > self.upper[i] + tol:
                out.append(
                    f"{name} = {np.rad2deg(q[i]):.1f} deg outside "
                    f"[{np.rad2deg(self.lower[i]):.1f}, {np.rad2deg(self.upper[i]):.1f}]"
                )
        return out

    def widened(self, margin_rad: float) -> JointRanges:
        """The same limits moved outward by ``margin_rad`` on each side."""
        return JointRanges(self.lower - margin_rad, self.upper + margin_rad, self.source)

    @classmethod
    def from_degrees(
        cls, lower_deg: Iterable[float], upper_deg: Iterable[float], source: str = "user"
    ) -> JointRanges:
        """Build from limits in degrees."""
        return cls(
            np.deg2rad(np.asarray(list(lower_deg), float)),
            np.deg2rad(np.asarray(list(upper_deg), float)),
            source,
        )

    @classmethod
    def from_trials(cls, trials: Iterable[Any], margin_rad: float = 0.0) -> JointRanges:
        """Limits from a subject's own range-of-motion trials: min and max per joint.

        Args:
            trials: Arrays of joint angles [rad], each (N, 10); NaN frames are ignored.
            margin_rad: Added outside each extreme.

        Raises:
            JointLimitError: No finite frame, or a joint that never moves (min == max).
        """
        stacked = [np.asarray(t, dtype=float).reshape(-1, NUM_JOINTS) for t in trials]
        if not stacked:
            raise JointLimitError("from_trials needs at least one trial")
        q = np.concatenate(stacked)
        q = q[np.all(np.isfinite(q), axis=1)]
        if q.shape[0] == 0:
            raise JointLimitError("the range-of-motion trials have no finite frame")
        return cls(q.min(axis=0) - margin_rad, q.max(axis=0) + margin_rad, "trials")


def default_ranges() -> JointRanges:
    """The Table 3.8 averages in the model's convention (see the module docstring)."""
    from rhubm_qp.body.conventions import matlab_to_opensim_per_joint

    matlab = np.array(TABLE_3_8_MATLAB_DEG)
    j_a = matlab_to_opensim_per_joint(np.deg2rad(matlab[:, 0]))
    j_b = matlab_to_opensim_per_joint(np.deg2rad(matlab[:, 1]))
    lo_os, hi_os = np.minimum(j_a, j_b), np.maximum(j_a, j_b)
    lower = np.empty(NUM_JOINTS)
    upper = np.empty(NUM_JOINTS)
    # Per-joint reading of each OpenSim coordinate as the model joint of the same anatomy.
    # (OpenSim order: extension, bending, rotation; model order: lateral flexion, flexion, ...)
    lower[0], upper[0] = lo_os[1], hi_os[1]  # lateral flexion = bending
    lower[1], upper[1] = -hi_os[0], -lo_os[0]  # flexion = -extension
    half_rot = np.deg2rad(TABLE_3_8_ROM_DEG[2]) / 2.0
    lower[2], upper[2] = -half_rot, half_rot
    lower[3], upper[3] = lo_os[3], hi_os[3]
    lower[4], upper[4] = -hi_os[4], -lo_os[4]  # elevation = -arm_add
    half_axial = np.deg2rad(TABLE_3_8_ROM_DEG[5]) / 2.0
    lower[5], upper[5] = -upper[3] - half_axial, -lower[3] + half_axial
    for i in range(6, NUM_JOINTS):
        lower[i], upper[i] = lo_os[i], hi_os[i]
    return JointRanges(lower, upper, "table-3.8")
