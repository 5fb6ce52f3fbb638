"""Angle conventions: the model's q, OpenSim's Rajagopal coordinates, the dissertation's
"MATLAB" space.

**OpenSim (Rajagopal et al. 2016).** Coordinates, in this order (:data:`OPENSIM_NAMES`):
``lumbar_extension, lumbar_bending, lumbar_rotation`` (torso in pelvis, body-fixed Z-X-Y),
``arm_flex_r, arm_add_r, arm_rot_r`` (humerus in torso, body-fixed Z-X-Y),
``elbow_flex_r, pro_sup_r, wrist_flex_r, wrist_dev_r``. Axes as ISB (x forward, y up,
z right). Signs: positive ``arm_flex_r`` raises the arm forward, negative ``arm_add_r`` raises
it sideways, positive ``elbow_flex_r`` flexes, negative ``lumbar_extension`` bends forward,
positive ``lumbar_bending`` bends to the right, positive ``lumbar_rotation`` turns the chest
left, positive ``pro_sup_r`` pronates, positive ``wrist_flex_r`` flexes (palm side),
positive ``wrist_dev_r`` is ulnar deviation. All zero: standing, arm at the side, palm
forward -- the model's ``q = 0``. :func:`to_opensim_array` writes, per posture, the equivalent
coordinate set inside the Rajagopal 2016 ranges where one exists (:mod:`rhubm_qp.body.rajagopal`).

The torso (model X-Z-Y vs OpenSim Z-X-Y) and the shoulder (model Y-X-Y vs OpenSim Z-X-Y) order
their rotations differently, so they are converted through the segment orientation, not angle
by angle. Elbow, pronation and wrist (Z then X, as the model) map one to one.

**The shoulder's singular posture.** With the humerus hanging (elevation 0) the plane of
elevation q4 is undefined and only ``q4 + q6`` is determined. Below an elevation of
:data:`GIMBAL_EPS` rad the plane is set to the ``reference`` plane (0 unless given; pass the
previous frame's q4 to stay continuous along a trajectory) and the whole axial turn goes to q6.
This choice is continuous over the singular set and along trajectories.

**The dissertation's "MATLAB" space** (Table 3.6): per joint, ``M = offset + sign * J`` with
J the OpenSim coordinate. Three entries of the printed table contradict the dissertation's own
joint-range tables and are corrected here (each stated in :data:`MATLAB_MAP`):
torso rotation ``270 - J3`` (printed ``90 - J3``; Tables 3.8-3.12 cluster near 270),
shoulder abduction ``M5 = arm_add`` (printed ``-J5`` with J5 the abduction angle: reading it
as ``-arm_add`` would make the drinking task of Table 3.10 an adduction of 29-67 deg), wrist
deviation ``180 + J10`` (printed ``180 - J10``, which makes 170..205 a 25 deg radial and 10 deg
ulnar range, the reverse of anatomy and of the OpenSim hand model's -10..25).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.validation import as_configuration, check_degrees_free
from rhubm_qp.exceptions import ConventionError

Array = NDArray[np.float64]

OPENSIM_NAMES: tuple[str, ...] = (
    "lumbar_extension",
    "lumbar_bending",
    "lumbar_rotation",
    "arm_flex_r",
    "arm_add_r",
    "arm_rot_r",
    "elbow_flex_r",
    "pro_sup_r",
    "wrist_flex_r",
    "wrist_dev_r",
)

#: Elevation [rad] below which the plane of elevation is taken from ``reference``.
GIMBAL_EPS = 1e-6

#: "MATLAB" space per model-order joint: (offset [deg], sign, OpenSim coordinate).
MATLAB_MAP: tuple[tuple[float, float, str], ...] = (
    (90.0, -1.0, "lumbar_bending"),
    (90.0, 1.0, "lumbar_extension"),
    (270.0, -1.0, "lumbar_rotation"),  # printed 90 - J3; see module docstring
    (0.0, 1.0, "arm_flex_r"),
    (0.0, 1.0, "arm_add_r"),  # printed -J5 with J5 = abduction
    (180.0, -1.0, "arm_rot_r"),
    (180.0, -1.0, "elbow_flex_r"),
    (90.0, -1.0, "pro_sup_r"),
    (90.0, -1.0, "wrist_flex_r"),
    (180.0, 1.0, "wrist_dev_r"),  # printed 180 - J10; see module docstring
)


def _rx(a: Array) -> Array:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2
    )


def _ry(a: Array) -> Array:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2
    )


def _rz(a: Array) -> Array:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def _zxy_angles(rot: Array) -> tuple[Array, Array, Array]:
    """Body-fixed Z-X-Y angles of ``R = Rz(a) Rx(b) Ry(c)``."""
    b = np.arcsin(np.clip(rot[..., 2, 1], -1.0, 1.0))
    a = np.arctan2(-rot[..., 0, 1], rot[..., 1, 1])
    c = np.arctan2(-rot[..., 2, 0], rot[..., 2, 2])
    return a, b, c


def _xzy_angles(rot: Array) -> tuple[Array, Array, Array]:
    """Body-fixed X-Z-Y angles of ``R = Rx(a) Rz(b) Ry(c)``."""
    b = np.arcsin(np.clip(-rot[..., 0, 1], -1.0, 1.0))
    a = np.arctan2(rot[..., 2, 1], rot[..., 1, 1])
    c = np.arctan2(rot[..., 0, 2], rot[..., 0, 0])
    return a, b, c


def torso_rotation_matrix(q: Array) -> Array:
    """Torso orientation in the base frame from model q1..q3: ``Rx(q1) Rz(-q2) Ry(q3)``."""
    return _rx(q[..., 0]) @ _rz(-q[..., 1]) @ _ry(q[..., 2])


def humerus_rotation_matrix(q: Array) -> Array:
    """Humerus orientation in the torso frame from q4..q6: ``Ry(q4) Rx(-q5) Ry(q6)``."""
    return _ry(q[..., 3]) @ _rx(-q[..., 4]) @ _ry(q[..., 5])


def shoulder_angles(rot: Array, reference: Array | float = 0.0) -> tuple[Array, Array, Array]:
    """Plane of elevation, elevation, axial rotation [rad] of ``R = Ry(q4) Rx(-q5) Ry(q6)``.

    Elevation is in [0, pi]. Where it is below :data:`GIMBAL_EPS`, q4 = ``reference`` and
    q6 carries the whole turn about the vertical.
    """
    sin_e = np.hypot(rot[..., 0, 1], rot[..., 2, 1])
    elevation = np.arctan2(sin_e, rot[..., 1, 1])
    plane = np.arctan2(-rot[..., 0, 1], -rot[..., 2, 1])
    axial = np.arctan2(-rot[..., 1, 0], rot[..., 1, 2])
    locked = sin_e < GIMBAL_EPS
    if np.any(locked):
        ref = np.broadcast_to(np.asarray(reference, dtype=float), plane.shape)
        # R ~ Ry(q4 + q6) Rx(0 or pi) ...: total turn about y from the first row.
        total = np.arctan2(rot[..., 0, 2], rot[..., 0, 0])
        plane = np.where(locked, ref, plane)
        axial = np.where(locked, _wrap(total - ref), axial)
    return plane, elevation, axial


def _wrap(a: Array) -> Array:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def _opensim_array(angles: Any) -> tuple[Array, bool]:
    if isinstance(angles, Mapping):
        unknown = sorted(set(angles) - set(OPENSIM_NAMES))
        if unknown:
            raise ConventionError(
                f"unknown OpenSim coordinate(s) {unknown}; expected some of {list(OPENSIM_NAMES)}"
            )
        values = {k: np.asarray(v, dtype=float) for k, v in angles.items()}
        shapes = {v.shape for v in values.values()}
        if len(shapes) > 1:
            raise ConventionError(f"coordinates have different shapes: {sorted(shapes)}")
        shape = shapes.pop() if shapes else ()
        if len(shape) > 1:
            raise ConventionError(f"each coordinate must be a scalar or (N,), got {shape}")
        n = shape[0] if shape else 1
        arr = np.zeros((n, NUM_JOINTS))
        for k, v in values.items():
            arr[:, OPENSIM_NAMES.index(k)] = v
        single = shape == ()
    else:
        try:
            arr, single = as_configuration(angles, "angles")
        except Exception as exc:
            raise ConventionError(str(exc)) from None
    if not np.all(np.isfinite(arr)):
        raise ConventionError("OpenSim angles must be finite")
    check_degrees_free(arr, "OpenSim angles", ConventionError)
    return arr, single


def from_opensim(angles: Any, reference: Any = None) -> Array:
    """Rajagopal coordinates [rad] to the model's q [rad].

    Args:
        angles: A dict of coordinate name to angle [rad] (scalar or (N,); missing names are 0),
            or an array (10,) / (N, 10) in :data:`OPENSIM_NAMES` order.
        reference: Plane of elevation [rad] to use at the hanging-arm singularity (scalar or
            (N,)); default 0.

    Returns:
        q, (10,) or (N, 10).
    """
    os_, single = _opensim_array(angles)
    torso = _rz(os_[:, 0]) @ _rx(os_[:, 1]) @ _ry(os_[:, 2])
    q1, b, q3 = _xzy_angles(torso)
    humerus = _rz(os_[:, 3]) @ _rx(os_[:, 4]) @ _ry(os_[:, 5])
    q4, q5, q6 = shoulder_angles(humerus, 0.0 if reference is None else reference)
    q = np.column_stack([q1, -b, q3, q4, q5, q6, os_[:, 6], os_[:, 7], os_[:, 8], os_[:, 9]])
    return q[0] if single else q


def to_opensim_array(q: Any, in_range: bool = True) -> Array:
    """The model's q [rad] to Rajagopal coordinates [rad] in :data:`OPENSIM_NAMES` order.

    Args:
        q: (10,) or (N, 10) [rad].
        in_range: True (default): of the coordinate sets giving the same torso and humerus
            orientations, the one inside the Rajagopal 2016 ranges where one exists, else the
            one closest to them (:func:`rhubm_qp.body.rajagopal.in_range_zxy`; values with no
            in-range equivalent, such as pronation past 90 deg, are kept). False: the Z-X-Y
            principal branch, ``lumbar_bending`` and ``arm_add_r`` in [-pi/2, pi/2] and the
            others in (-pi, pi], so that an arm abducted past 90 deg comes back as
            ``arm_flex_r = arm_rot_r = 180 deg`` (the branch the dissertation's "MATLAB" space
            is read on).
    """
    arr, single = as_configuration(q)
    e, b, r = _zxy_angles(torso_rotation_matrix(arr))
    f, a, rot = _zxy_angles(humerus_rotation_matrix(arr))
    out = np.column_stack([e, b, r, f, a, rot, arr[:, 6], arr[:, 7], arr[:, 8], arr[:, 9]])
    if in_range:
        from rhubm_qp.body.rajagopal import RAJAGOPAL_RANGES, in_range_single, in_range_zxy

        lo = np.array([RAJAGOPAL_RANGES[n][0] for n in OPENSIM_NAMES])
        hi = np.array([RAJAGOPAL_RANGES[n][1] for n in OPENSIM_NAMES])
        for cols in (slice(0, 3), slice(3, 6)):
            out[:, cols] = in_range_zxy(out[:, cols], lo[cols], hi[cols])
        for j in range(6, NUM_JOINTS):
            out[:, j] = in_range_single(out[:, j], lo[j], hi[j])
    return out[0] if single else out


def to_opensim(q: Any, in_range: bool = True) -> dict[str, Array]:
    """The model's q [rad] to a dict of Rajagopal coordinate name to angle [rad].

    Values are scalars for one posture, (N,) for a batch; ``from_opensim`` reads it back.
    ``in_range`` as in :func:`to_opensim_array`.
    """
    arr = to_opensim_array(q, in_range=in_range)
    return {name: arr[..., i] for i, name in enumerate(OPENSIM_NAMES)}


def matlab_to_opensim_per_joint(matlab: Array) -> Array:
    """Invert Table 3.6 joint by joint: "MATLAB" angles [rad] (model order) to OpenSim
    coordinates [rad] in :data:`OPENSIM_NAMES` order. Shapes (10,) or (N, 10)."""
    m = np.asarray(matlab, dtype=float)
    out = np.zeros_like(m)
    for i, (offset, sign, name) in enumerate(MATLAB_MAP):
        out[..., OPENSIM_NAMES.index(name)] = (m[..., i] - np.deg2rad(offset)) / sign
    return out


def from_matlab(matlab: Any, reference: Any = None) -> Array:
    """The dissertation's "MATLAB" joint angles [rad] (model order) to the model's q [rad]."""
    m = np.asarray(matlab, dtype=float)
    if m.shape[-1] != NUM_JOINTS or m.ndim > 2:
        raise ConventionError(f"expected (10,) or (N, 10) MATLAB angles, got {m.shape}")
    j = matlab_to_opensim_per_joint(m)
    # wrap the rotations into (-pi, pi] (the MATLAB torso rotation sits near 270 deg)
    return from_opensim(_wrap(j), reference)


def to_matlab(q: Any) -> Array:
    """The model's q [rad] to the dissertation's "MATLAB" angles [rad] (model order)."""
    j = to_opensim_array(q, in_range=False)
    out = np.zeros_like(j)
    for i, (offset, sign, name) in enumerate(MATLAB_MAP):
        out[..., i] = np.deg2rad(offset) + sign * j[..., OPENSIM_NAMES.index(name)]
    return out


#: The Euler-angle helpers under public names (the marker pipeline, :mod:`rhubm_qp.datasets.mocap`,
#: uses them): body-fixed Z-X-Y and X-Z-Y angles of stacks of rotations [rad].
zxy_angles = _zxy_angles
xzy_angles = _xzy_angles
