"""Rotation log/exp and the hand's pose error (dissertation section 3.5, eqs. 3.2-3.8).

The angular part of the pose error is the rotation vector ``phi k`` that turns the current hand
orientation ``R_C`` into the target ``R_T`` about a fixed axis of the base frame::

    omega = log(R_T R_C^T) = R_C log(R_C^T R_T)        (eq. 3.7: K^0 = R_C K)

Eq. 3.4 prints ``R_diff = R_T^T R_C``, whose log is the *negative* of ``log(R_C^T R_T)``; we use
the sign that points from the current to the target orientation (the sign an IK step needs).
Eq. 3.5 is misprinted; the angle is ``acos((trace(R) - 1) / 2)``. ``acos`` loses all accuracy
near 0 and pi, so the angle is computed as::

    phi = atan2(|vee(R - R^T)| / 2, (trace(R) - 1) / 2)

which is accurate over [0, pi]. The axis comes from the antisymmetric part ``vee(R - R^T) / 2 =
sin(phi) k`` (eq. 3.6) while ``cos(phi) >= 0``; for ``cos(phi) < 0`` (phi > 90 deg) it comes from
the symmetric part ``(R + R^T) / 2 - cos(phi) I = (1 - cos(phi)) k k^T``, whose largest column is
well conditioned up to and including phi = pi (where ``sin(phi) = 0`` makes eq. 3.6 0/0). The
sign of the axis is then taken from the antisymmetric part.

Every function accepts one matrix (3, 3) / (4, 4) or a stack (N, 3, 3) / (N, 4, 4).
:func:`pose_error_single` is the tracker's allocation-light path for one pose.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp._plumbing.jit import njit

Array = NDArray[np.float64]

#: Below this angle [rad] ``phi / sin(phi)`` is replaced by its series ``1 + phi^2 / 6``.
SMALL_ANGLE_RAD = 1e-6


def vee(matrix: Array) -> Array:
    """The vector ``[M21 - M12, M02 - M20, M10 - M01] / 2`` of (..., 3, 3), i.e. ``vee`` of the
    antisymmetric part of ``M`` (exactly ``vee(S)`` for a skew matrix ``S``)."""
    m = np.asarray(matrix, dtype=float)
    return 0.5 * np.stack(
        [m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]],
        axis=-1,
    )


def hat(vector: Array) -> Array:
    """The skew matrix ``[v]x`` of (..., 3), shape (..., 3, 3), with ``[v]x u = v x u``."""
    v = np.asarray(vector, dtype=float)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def log_so3(rotation: Array) -> Array:
    """Rotation vector ``phi k`` [rad] of (..., 3, 3) rotations, shape (..., 3), |phi k| <= pi.

    Uses the atan2 angle and the symmetric-part axis for phi > 90 deg (module docstring). At
    exactly phi = pi the sign of ``k`` is arbitrary (both are the same rotation).
    """
    r = np.asarray(rotation, dtype=float)
    s = vee(r)  # sin(phi) k
    sin_phi = np.linalg.norm(s, axis=-1)
    cos_phi = 0.5 * (np.trace(r, axis1=-2, axis2=-1) - 1.0)
    phi = np.arctan2(sin_phi, cos_phi)
    # Small and moderate angles: phi / sin(phi) * s (series near 0).
    small = phi < SMALL_ANGLE_RAD
    safe_sin = np.where(small, 1.0, sin_phi)
    factor = np.where(small, 1.0 + phi**2 / 6.0, phi / safe_sin)
    out = factor[..., None] * s
    large = cos_phi < 0.0
    if np.any(large):
        sym = 0.5 * (r + np.swapaxes(r, -1, -2)) - cos_phi[..., None, None] * np.eye(3)
        diag = np.diagonal(sym, axis1=-2, axis2=-1)  # (1 - cos) k_i^2
        j = np.argmax(diag, axis=-1)
        column = np.take_along_axis(sym, j[..., None, None], axis=-1)[..., 0]  # (1-cos) k_j k
        pivot = np.take_along_axis(diag, j[..., None], axis=-1)
        # pivot (1 - cos) = ((1 - cos) k_j)^2 >= (1 - cos)^2 / 3 > 1/3 where cos < 0.
        norm = np.sqrt(np.maximum(pivot[..., 0] * (1.0 - cos_phi), 1e-300))
        axis = column / norm[..., None]
        sign = np.where(np.sum(axis * s, axis=-1) < 0.0, -1.0, 1.0)
        out = np.where(large[..., None], (sign * phi)[..., None] * axis, out)
    return out


def exp_so3(rotvec: Array) -> Array:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) [rad] (Rodrigues' formula)."""
    v = np.asarray(rotvec, dtype=float)
    phi = np.linalg.norm(v, axis=-1)
    small = phi < SMALL_ANGLE_RAD
    safe = np.where(small, 1.0, phi)
    a = np.where(small, 1.0 - phi**2 / 6.0, np.sin(phi) / safe)  # sin(phi) / phi
    b = np.where(small, 0.5 - phi**2 / 24.0, (1.0 - np.cos(phi)) / safe**2)  # (1-cos)/phi^2
    k = hat(v)
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * (k @ k)


def rotation_error(rotation_current: Array, rotation_target: Array) -> Array:
    """Base-frame rotation vector [rad] taking ``R_C`` to ``R_T``: ``log(R_T R_C^T)``, (..., 3).

    Equals ``R_C log(R_C^T R_T)`` (eq. 3.7 with the sign of module docstring).
    """
    rc = np.asarray(rotation_current, dtype=float)
    rt = np.asarray(rotation_target, dtype=float)
    return log_so3(rt @ np.swapaxes(rc, -1, -2))


class PoseError(NamedTuple):
    """The hand's pose error in the base frame.

    Attributes:
        error6: ``[p_T - p_C; log(R_T R_C^T)]`` [m; rad], shape (..., 6).
        position_error: ``|p_T - p_C|`` [m], shape (...).
        angle_error: Rotation angle between the two orientations [rad] in [0, pi], shape (...).
    """

    error6: Array
    position_error: Array
    angle_error: Array


def pose_error(transform_current: Array, transform_target: Array) -> PoseError:
    """Pose error of hand poses (4, 4) or (N, 4, 4) in the base frame (eqs. 3.2-3.8).

    The linear part is ``p_T - p_C`` (eq. 3.2), the angular part the rotation vector of
    :func:`rotation_error`; the two stacked are the 6-vector a full IK step would remove.
    """
    tc = np.asarray(transform_current, dtype=float)
    tt = np.asarray(transform_target, dtype=float)
    dp = tt[..., :3, 3] - tc[..., :3, 3]
    dr = rotation_error(tc[..., :3, :3], tt[..., :3, :3])
    return PoseError(
        np.concatenate([dp, dr], axis=-1),
        np.linalg.norm(dp, axis=-1),
        np.linalg.norm(dr, axis=-1),
    )


def _log_so3_single(r: list[float]) -> tuple[float, float, float, float]:
    """:func:`log_so3` of one rotation given as its 9 entries (row-major) in plain floats.

    Returns the rotation vector and its angle. Pure-Python arithmetic: for one 3x3 matrix this is
    several times faster than the array version (no temporaries).
    """
    return _log_so3_entries(*r)


def _log_so3_entries(
    r00: float,
    r01: float,
    r02: float,
    r10: float,
    r11: float,
    r12: float,
    r20: float,
    r21: float,
    r22: float,
) -> tuple[float, float, float, float]:
    """:func:`_log_so3_single` of the 9 entries as arguments (plain floats; also compiled, for
    :func:`pose_error_single`'s kernel)."""
    sx, sy, sz = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)
    sin_phi = math.sqrt(sx * sx + sy * sy + sz * sz)
    cos_phi = 0.5 * (r00 + r11 + r22 - 1.0)
    phi = math.atan2(sin_phi, cos_phi)
    if cos_phi >= 0.0:
        f = 1.0 + phi * phi / 6.0 if phi < SMALL_ANGLE_RAD else phi / sin_phi
        return f * sx, f * sy, f * sz, phi
    one_minus_cos = 1.0 - cos_phi
    d0, d1, d2 = r00 - cos_phi, r11 - cos_phi, r22 - cos_phi  # (1 - cos) k_i^2
    if d0 >= d1 and d0 >= d2:
        c0, c1, c2 = d0, 0.5 * (r10 + r01), 0.5 * (r20 + r02)
        pivot = d0
    elif d1 >= d2:
        c0, c1, c2 = 0.5 * (r01 + r10), d1, 0.5 * (r21 + r12)
        pivot = d1
    else:
        c0, c1, c2 = 0.5 * (r02 + r20), 0.5 * (r12 + r21), d2
        pivot = d2
    scale = phi / math.sqrt(max(pivot * one_minus_cos, 1e-300))
    if c0 * sx + c1 * sy + c2 * sz < 0.0:
        scale = -scale
    return scale * c0, scale * c1, scale * c2, phi


def _pose_error_into(tc: Array, tt: Array, out: Array) -> tuple[float, float]:
    """:func:`pose_error_single` as scalar loops (compiled: :data:`_POSE_ERROR`)."""
    m00 = tt[0, 0] * tc[0, 0] + tt[0, 1] * tc[0, 1] + tt[0, 2] * tc[0, 2]
    m01 = tt[0, 0] * tc[1, 0] + tt[0, 1] * tc[1, 1] + tt[0, 2] * tc[1, 2]
    m02 = tt[0, 0] * tc[2, 0] + tt[0, 1] * tc[2, 1] + tt[0, 2] * tc[2, 2]
    m10 = tt[1, 0] * tc[0, 0] + tt[1, 1] * tc[0, 1] + tt[1, 2] * tc[0, 2]
    m11 = tt[1, 0] * tc[1, 0] + tt[1, 1] * tc[1, 1] + tt[1, 2] * tc[1, 2]
    m12 = tt[1, 0] * tc[2, 0] + tt[1, 1] * tc[2, 1] + tt[1, 2] * tc[2, 2]
    m20 = tt[2, 0] * tc[0, 0] + tt[2, 1] * tc[0, 1] + tt[2, 2] * tc[0, 2]
    m21 = tt[2, 0] * tc[1, 0] + tt[2, 1] * tc[1, 1] + tt[2, 2] * tc[1, 2]
    m22 = tt[2, 0] * tc[2, 0] + tt[2, 1] * tc[2, 1] + tt[2, 2] * tc[2, 2]
    wx, wy, wz, phi = _LOG_SO3(m00, m01, m02, m10, m11, m12, m20, m21, m22)
    px = tt[0, 3] - tc[0, 3]
    py = tt[1, 3] - tc[1, 3]
    pz = tt[2, 3] - tc[2, 3]
    out[0], out[1], out[2] = px, py, pz
    out[3], out[4], out[5] = wx, wy, wz
    return math.sqrt(px * px + py * py + pz * pz), phi


#: The compiled log and pose error (numba, the ``fast`` extra), or None (the numpy code).
_LOG_SO3 = njit(_log_so3_entries)
_POSE_ERROR = njit(_pose_error_into) if _LOG_SO3 is not None else None


def pose_error_single(
    transform_current: Array, transform_target: Array, out: Array
) -> tuple[float, float]:
    """One pose's error (:func:`pose_error`) written into ``out`` (6,); returns (position [m],
    angle [rad]).

    The tracker's hot path: no validation, one small matmul, the log in plain floats; with
    numba (the ``fast`` extra) all of it compiled in one call (the same operations, to
    rounding: numpy's 3 x 3 product may fuse a multiply and an add).
    """
    if _POSE_ERROR is not None:
        return _pose_error_compiled(transform_current, transform_target, out)
    return _pose_error_numpy(transform_current, transform_target, out)


def _pose_error_compiled(*args: Any) -> tuple[float, float]:
    """The first call compiles (or loads) :data:`_POSE_ERROR` and puts its numba dispatcher
    in this name's place: the tracker's later calls (one per iteration) go to it directly,
    without the lazy kernel's two Python calls (~0.5 us of ~1 us)."""
    global _pose_error_compiled
    assert _POSE_ERROR is not None
    _pose_error_compiled = _POSE_ERROR.dispatcher
    return _pose_error_compiled(*args)


def _pose_error_numpy(
    transform_current: Array, transform_target: Array, out: Array
) -> tuple[float, float]:
    """:func:`pose_error_single` without numba (the tests compare the two)."""
    rc = transform_current[:3, :3]
    rt = transform_target[:3, :3]
    dp = transform_target[:3, 3] - transform_current[:3, 3]
    wx, wy, wz, phi = _log_so3_single((rt @ rc.T).ravel().tolist())
    out[:3] = dp
    out[3], out[4], out[5] = wx, wy, wz
    px, py, pz = dp.tolist()
    return math.sqrt(px * px + py * py + pz * pz), phi
