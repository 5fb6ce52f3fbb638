"""The hand Jacobian and its derivative (the kinematic Hessian), shared by the criteria.

For revolute joints with unit axes ``z_i`` (positive direction, base frame) through points
``o_i``, and the palm centre ``p``, the geometric Jacobian columns are ``Jv_i = z_i x (p - o_i)``
and ``Jw_i = z_i``. Their derivatives (Haviland and Corke, "Manipulator differential kinematics,
part I", IEEE RAM 2023, eq. 45; the ``hessian0`` of robotics-toolbox-python) are::

    d Jw_i / d q_j = z_j x z_i            (j < i),  0 otherwise
    d Jv_i / d q_j = z_min(i,j) x Jv_max(i,j)

The same linear rule holds for the Jacobian of any point fixed to the chain, and so for a
mass-weighted sum of such Jacobians (used by the gravity load).

Every criterion gradient here is a contraction ``g_j = sum_i K_i . d columns_i / d q_j`` with
some (N, 10, 3) ``K``. :func:`contract_hessian` evaluates it in O(n) without forming the
n x n Hessian, by the triple-product identity ``a . (b x c) = b . (c x a)``::

    linear:  g_j = z_j . sum_{i >= j} (Jv_i x K_i)  +  Jv_j . sum_{i < j} (K_i x z_i)
    angular: g_j = z_j . sum_{i > j} (z_i x K_i)

:func:`hessian` forms the full tensor (for reference and tests).

**One posture** (the criteria's ``value_at`` / ``gradient_at`` on a
:class:`~rhubm_qp.body.kinematics.PostureKinematics`): there numpy's per-call cost, not the
arithmetic, sets the time. With numba (the ``fast`` extra, :mod:`rhubm_qp._plumbing.jit`) the
gradients of LM/AM, LVR/AVR and LMA/AMA are one compiled call each
(:func:`manipulability_gradient`, :func:`velocity_ratio_gradient`,
:func:`mechanical_advantage_gradient`) on the posture's hand Jacobian as the record holds it
(the axes are its angular rows): the block's Gram matrix and adjugate, ``y``, the ``K`` of the
criterion and the O(n) contraction above (:func:`contract_into`), no Hessian formed; about
1.5-3 us a call instead of 17-40 us (``benchmarks/bench_gradients.py``). **Decision: the numpy
code stays** as each criterion's ``_numpy_gradient_at``, the path without numba
(``RHUBM_QP_NO_JIT=1``) or for a Jacobian that is not a float64 (6, 10) array
(:func:`compiled_jacobian`): there the full Hessian in the layout of
:func:`rhubm_qp.body.kinematics.chain_hessian` (four numpy calls, cached per posture) makes every
contraction two matrix-vector products (:meth:`rhubm_qp.body.kinematics.ChainHessian.contract`),
and the Gram matrices are inverted by cofactors (:func:`gram_adjugate_single`). The two paths
do the same steps with the same scalar formulas (the cofactors, the singular and zero-direction
tests, the scale factors); they differ in the order of the sums: numpy's matrix products go
through BLAS (its own order, maybe fused multiply-adds) and its contraction sums the Hessian
table, the kernel sums in joint order and contracts by the triple product. So the gradients
agree to rounding (about 1e-14 of their largest component; ``tests/test_gradient_kernels.py``),
not bit for bit; the compiled kernels equal their own Python source bit for bit.

Layout: ``columns[n, i, :]`` is column i of the 3 x 10 block, ``hessian[n, j, i, :]`` is
``d columns[n, i, :] / d q_j``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp._plumbing.jit import njit
from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.kinematics import LEVI_CIVITA_9, dh_frames
from rhubm_qp.criteria.context import ZERO_DIRECTION, Part

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

_JOINT = np.arange(NUM_JOINTS)
LO = np.minimum.outer(_JOINT, _JOINT)  # [j, i] -> min(i, j)
HI = np.maximum.outer(_JOINT, _JOINT)  # [j, i] -> max(i, j)
_BEFORE = (_JOINT[:, None] < _JOINT[None, :])[..., None]  # [j, i]: j < i

#: det(A) <= SINGULAR_RTOL * (trace(A) / 3)^3 counts as singular for a 3 x 3 Gram matrix A.
SINGULAR_RTOL = 1e-12
#: ``tau^T W tau`` below this fraction of ``sum_i W_i |J_i|^2`` counts as "no torque needed"
#: (:mod:`rhubm_qp.criteria.mechanical_advantage`).
NO_TORQUE_RTOL = 1e-24


_LEVI_CIVITA = LEVI_CIVITA_9.reshape(3, 3, 3)
#: Below this many elements one einsum beats the component formula (per-call overhead).
_SMALL = 600


def cross(a: Array, b: Array) -> Array:
    """``a x b`` over the last axis, faster than numpy.cross for both small and large batches."""
    if a.size <= _SMALL and b.size <= _SMALL:
        return np.einsum("ijk,...j,...k->...i", _LEVI_CIVITA, a, b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def axes_origins(model: UpperBodyModel, frames: Array) -> tuple[Array, Array]:
    """Signed joint axes and points on them, each (N, 10, 3), from DH frames (N, 11, 4, 4)."""
    return frames[:, 1:, :3, 2] * model.sign[None, :, None], frames[:, 1:, :3, 3]


def hand_axes_columns(model: UpperBodyModel, q: Array, part: Part) -> tuple[Array, Array]:
    """Joint axes and the hand's linear or angular Jacobian columns, each (N, 10, 3), at
    validated postures ``q`` (N, 10)."""
    frames = dh_frames(model.geometry, q)
    axes, origins = axes_origins(model, frames)
    if part == "angular":
        return axes, axes
    palm = frames[:, 10, :3, :3] @ model.transform_10_to_hand[:3, 3] + frames[:, 10, :3, 3]
    return axes, cross(axes, palm[:, None, :] - origins)


def contract_hessian(axes: Array, columns: Array, k: Array, part: Part) -> Array:
    """``g[n, j] = sum_i k[n, i] . d columns[n, i] / d q_j``, (N, 10), in O(n) per posture."""
    if part == "angular":
        c = cross(axes, k)
        after = np.cumsum(c[:, ::-1], axis=1)[:, ::-1] - c  # sum over i > j
        return np.einsum("nja,nja->nj", axes, after)
    c = cross(columns, k)
    from_j = np.cumsum(c[:, ::-1], axis=1)[:, ::-1]  # sum over i >= j
    d = cross(k, axes)
    before = np.cumsum(d, axis=1) - d  # sum over i < j
    return np.einsum("nja,nja->nj", axes, from_j) + np.einsum("nja,nja->nj", columns, before)


def hessian(axes: Array, columns: Array, part: Part) -> Array:
    """The full derivative ``d columns_i / d q_j`` as (N, 10, 10, 3) [n, j, i]."""
    if part == "angular":
        return cross(axes[:, :, None, :], axes[:, None, :, :]) * _BEFORE
    return cross(axes[:, LO], columns[:, HI])


# ------------------------------------------------------------------------- one posture
def jacobian_block(kinematics: PostureKinematics, part: Part) -> Array:
    """``Jv`` (``"linear"``) or ``Jw`` (``"angular"``, the signed axes) (3, 10) of the posture
    ``kinematics`` holds."""
    jacobian = kinematics.jacobian
    return jacobian[:3] if part == "linear" else jacobian[3:]


class GramAdjugate(NamedTuple):
    """Adjugate (3, 3), determinant and regularity of a 3 x 3 matrix: the inverse is
    ``adjugate / det`` where ``regular`` (the adjugate is zeros where not)."""

    adjugate: Array
    det: float
    regular: bool


def gram_adjugate_single(matrix: Array) -> GramAdjugate:
    """:func:`gram_inverse` of one symmetric 3 x 3 matrix by cofactors, the division by the
    determinant left to the caller (who folds it into a scale it applies anyway)."""
    a, b, c, d, e, f, g, h, i = matrix.ravel().tolist()
    c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c00 + b * c01 + c * c02
    scale = (a + e + i) / 3.0
    if not det > SINGULAR_RTOL * scale**3:
        return GramAdjugate(np.zeros((3, 3)), det, False)
    col1 = (c * h - b * i, a * i - c * g, b * g - a * h)  # columns 1 and 2 of the adjugate
    col2 = (b * f - c * e, c * d - a * f, a * e - b * d)
    adjugate = (c00, col1[0], col2[0], c01, col1[1], col2[1], c02, col1[2], col2[2])
    return GramAdjugate(np.array(adjugate).reshape(3, 3), det, True)


def det3(matrix: Array) -> float:
    """Determinant of one 3 x 3 matrix (the cofactor expansion of :func:`gram_adjugate_single`)."""
    a, b, c, d, e, f, g, h, i = matrix.ravel().tolist()
    return float(a * (e * i - f * h) + b * (f * g - d * i) + c * (d * h - e * g))


# ------------------------------------------------------------ one posture, compiled
def contract_into(jac: Array, linear: bool, k: Array, out: Array) -> None:
    """``out[j] = sum_i k[:, i] . d c_i / d q_j`` (10,) for the columns ``c`` of the linear
    (``linear``) or angular block of the hand Jacobian ``jac`` (6, 10) and ``k`` (3, 10): the
    contraction of :meth:`~rhubm_qp.body.kinematics.ChainHessian.contract` without the
    Hessian, by the triple-product form of :func:`contract_hessian` (two passes over the
    joints: the sums over ``i >= j`` (``i > j``) from the hand down, over ``i < j`` up)."""
    sx = sy = sz = 0.0
    if linear:
        for j in range(9, -1, -1):  # z_j . sum_{i >= j} (c_i x k_i)
            cx, cy, cz = jac[0, j], jac[1, j], jac[2, j]
            kx, ky, kz = k[0, j], k[1, j], k[2, j]
            sx += cy * kz - cz * ky
            sy += cz * kx - cx * kz
            sz += cx * ky - cy * kx
            out[j] = jac[3, j] * sx + jac[4, j] * sy + jac[5, j] * sz
        sx = sy = sz = 0.0
        for j in range(10):  # + c_j . sum_{i < j} (k_i x z_i)
            out[j] += jac[0, j] * sx + jac[1, j] * sy + jac[2, j] * sz
            zx, zy, zz = jac[3, j], jac[4, j], jac[5, j]
            kx, ky, kz = k[0, j], k[1, j], k[2, j]
            sx += ky * zz - kz * zy
            sy += kz * zx - kx * zz
            sz += kx * zy - ky * zx
    else:
        for j in range(9, -1, -1):  # z_j . sum_{i > j} (z_i x k_i)
            zx, zy, zz = jac[3, j], jac[4, j], jac[5, j]
            out[j] = zx * sx + zy * sy + zz * sz
            kx, ky, kz = k[0, j], k[1, j], k[2, j]
            sx += zy * kz - zz * ky
            sy += zz * kx - zx * kz
            sz += zx * ky - zy * kx


def adjugate_into(matrix: Array, adjugate: Array) -> float:
    """:func:`gram_adjugate_single` compiled: the adjugate of ``matrix`` (3, 3) into
    ``adjugate`` and the determinant, or NaN where the matrix counts as singular (the adjugate
    is then not written). The same operations in the same order."""
    a, b, c = matrix[0, 0], matrix[0, 1], matrix[0, 2]
    d, e, f = matrix[1, 0], matrix[1, 1], matrix[1, 2]
    g, h, i = matrix[2, 0], matrix[2, 1], matrix[2, 2]
    c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c00 + b * c01 + c * c02
    scale = (a + e + i) / 3.0
    if not det > SINGULAR_RTOL * scale**3.0:  # pow(), as gram_adjugate_single's scale**3
        return math.nan
    adjugate[0, 0], adjugate[0, 1], adjugate[0, 2] = c00, c * h - b * i, b * f - c * e
    adjugate[1, 0], adjugate[1, 1], adjugate[1, 2] = c01, a * i - c * g, c * d - a * f
    adjugate[2, 0], adjugate[2, 1], adjugate[2, 2] = c02, b * g - a * h, a * e - b * d
    return det


def manipulability_gradient(jac: Array, linear: bool, out: Array) -> None:
    """The gradient of :class:`~rhubm_qp.criteria.manipulability.Manipulability` (LM, AM) at
    the posture of the hand Jacobian ``jac`` (6, 10) into ``out`` (10,): the operations of its
    numpy ``gradient_at`` (the Gram matrix, its adjugate, ``m A^-1 J``, the contraction), 0 at
    a singular posture."""
    r = 0 if linear else 3
    gram = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            s = 0.0
            for i in range(10):
                s += jac[r + a, i] * jac[r + b, i]
            gram[a, b] = s
    adjugate = np.empty((3, 3))
    det = ADJUGATE(gram, adjugate)
    if math.isnan(det):
        for j in range(10):
            out[j] = 0.0
        return
    inverse_root = 1.0 / math.sqrt(det)
    k = np.empty((3, 10))
    for a in range(3):
        for i in range(10):
            s = 0.0
            for b in range(3):
                s += adjugate[a, b] * jac[r + b, i]
            k[a, i] = s * inverse_root  # m A^-1 J, m = sqrt(det A)
    CONTRACT(jac, linear, k, out)


def unit_into(direction: Array, offset: int, unit: Array) -> bool:
    """:func:`~rhubm_qp.criteria.context.unit_direction` compiled: the unit vector of
    ``direction[offset:offset + 3]`` into ``unit`` (3,); False (``unit`` not written) for a
    direction shorter than ``ZERO_DIRECTION``. The same operations."""
    x, y, z = direction[offset], direction[offset + 1], direction[offset + 2]
    norm = math.sqrt(x * x + y * y + z * z)
    if not norm > ZERO_DIRECTION:
        return False
    inverse = 1.0 / norm
    unit[0], unit[1], unit[2] = x * inverse, y * inverse, z * inverse
    return True


def velocity_ratio_gradient(
    jac: Array, linear: bool, direction: Array, offset: int, weights: Array, out: Array
) -> None:
    """The gradient of :class:`~rhubm_qp.criteria.velocity_ratio.VelocityRatio` (LVR, AVR)
    into ``out`` (10,) for the direction of motion ``direction[offset:offset + 3]``
    (:func:`~rhubm_qp.criteria.context.direction_row`) and the joint weights ``weights`` (10,):
    the operations of its numpy ``gradient_at`` (``u``, ``B = J W^-1 J^T``, ``y = B^-1 u``,
    ``VR = 1 / u.y``, ``k = 2 VR^2 y (W^-1 J^T y)^T``, the contraction), 0 where VR is defined
    as 0 (the hand at rest, a singular ``B``)."""
    r = 0 if linear else 3
    unit = np.empty(3)
    if not UNIT(direction, offset, unit):
        for j in range(10):
            out[j] = 0.0
        return
    inverse_weights = np.empty(10)
    for i in range(10):
        inverse_weights[i] = 1.0 / weights[i]
    gram = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            s = 0.0
            for i in range(10):
                s += (jac[r + a, i] * inverse_weights[i]) * jac[r + b, i]
            gram[a, b] = s
    adjugate = np.empty((3, 3))
    det = ADJUGATE(gram, adjugate)
    denominator = 0.0
    y = np.zeros(3)
    if not math.isnan(det):
        inverse_det = 1.0 / det
        for a in range(3):
            s = 0.0
            for b in range(3):
                s += adjugate[a, b] * (unit[b] * inverse_det)
            y[a] = s  # B^-1 u
        denominator = unit[0] * y[0] + unit[1] * y[1] + unit[2] * y[2]
    if not denominator > 0.0:
        for j in range(10):
            out[j] = 0.0
        return
    value = 1.0 / denominator
    scale = 2.0 * value**2.0  # pow(), as Python's value**2
    k = np.empty((3, 10))
    for i in range(10):
        v = (y[0] * jac[r, i] + y[1] * jac[r + 1, i] + y[2] * jac[r + 2, i]) * inverse_weights[i]
        for a in range(3):
            k[a, i] = (y[a] * scale) * v  # 2 VR^2 y v_i
    CONTRACT(jac, linear, k, out)


def mechanical_advantage_gradient(
    jac: Array, linear: bool, direction: Array, offset: int, weights: Array, out: Array
) -> None:
    """The gradient of :class:`~rhubm_qp.criteria.mechanical_advantage.MechanicalAdvantage`
    (LMA, AMA) into ``out`` (10,), arguments as :func:`velocity_ratio_gradient`: the
    operations of its numpy ``gradient_at`` (``u``, ``tau = J^T u``,
    ``MA = 1 / sqrt(tau^T W tau)``, ``k = -MA^3 u (W tau)^T``, the contraction), 0 where MA is
    defined as 0 (the hand at rest, no torque needed)."""
    r = 0 if linear else 3
    unit = np.empty(3)
    if not UNIT(direction, offset, unit):
        for j in range(10):
            out[j] = 0.0
        return
    weighted_tau = np.empty(10)
    squared = 0.0
    scale = 0.0
    for i in range(10):
        c0, c1, c2 = jac[r, i], jac[r + 1, i], jac[r + 2, i]
        tau = unit[0] * c0 + unit[1] * c1 + unit[2] * c2
        weighted_tau[i] = weights[i] * tau
        squared += weighted_tau[i] * tau
        scale += ((c0 * c0 + c1 * c1) + c2 * c2) * weights[i]
    if not squared > NO_TORQUE_RTOL * scale:
        for j in range(10):
            out[j] = 0.0
        return
    value = 1.0 / math.sqrt(squared)
    factor = -(value**3.0)  # pow(), as Python's value**3 (numba: products for an int power)
    k = np.empty((3, 10))
    for a in range(3):
        ua = unit[a] * factor
        for i in range(10):
            k[a, i] = ua * weighted_tau[i]  # -MA^3 u W_i tau_i
    CONTRACT(jac, linear, k, out)


#: The compiled kernels (:mod:`rhubm_qp._plumbing.jit`), or None without numba: the criteria's
#: ``gradient_at`` then keep their numpy code.
CONTRACT = njit(contract_into)
ADJUGATE = njit(adjugate_into)
UNIT = njit(unit_into)
MANIPULABILITY_GRADIENT = njit(manipulability_gradient)
VELOCITY_RATIO_GRADIENT = njit(velocity_ratio_gradient)
MECHANICAL_ADVANTAGE_GRADIENT = njit(mechanical_advantage_gradient)

_FLOAT64 = np.dtype(np.float64)


def compiled_jacobian(kinematics: PostureKinematics) -> Array | None:
    """The posture's hand Jacobian if the compiled gradients can take it (numba there, a
    float64 (6, 10) array: any the package makes; a caller's ``adopt`` may pass another),
    else None (the numpy code then)."""
    jacobian = kinematics.jacobian
    if (
        CONTRACT is None
        or jacobian.__class__ is not np.ndarray
        or jacobian.dtype is not _FLOAT64
        or jacobian.shape != _SHAPE
    ):
        return None
    return jacobian


_SHAPE = (6, NUM_JOINTS)


# ----------------------------------------------------------------------------- batches
def gram(columns: Array, weights: Array | None = None) -> Array:
    """``J W^-1 J^T`` (or ``J J^T``), (N, 3, 3), from columns (N, 10, 3) and ``1/W`` (10,)."""
    if weights is None:
        return np.einsum("nia,nib->nab", columns, columns)
    return np.einsum("nia,i,nib->nab", columns, weights, columns)


def gram_inverse(matrix: Array) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Inverse (N, 3, 3), determinant (N,) and regular-mask (N,) of 3 x 3 Gram matrices.

    The inverse is 0 where the matrix is singular (``det <= SINGULAR_RTOL (trace / 3)^3``);
    never raises.
    """
    det: Array = np.linalg.det(matrix)
    scale = np.einsum("nii->n", matrix) / 3.0
    regular: NDArray[np.bool_] = det > SINGULAR_RTOL * scale**3
    if regular.all():
        inverse = np.linalg.inv(matrix).astype(np.float64, copy=False)
        return inverse, det, regular
    inverse = np.zeros_like(matrix)
    if regular.any():
        inverse[regular] = np.linalg.inv(matrix[regular])
    return inverse, det, regular
