"""The kinematic Hessian of one posture: derivatives of Jacobian columns (see
:mod:`rhubm_qp.body.kinematics`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS

Array = NDArray[np.float64]

#: The Levi-Civita symbol as (3, 9): ``(a x b)_i = sum_jk eps_ijk a_j b_k``, i.e. the cross
#: products of many vector pairs as one matrix product with their outer products.
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
LEVI_CIVITA_9: Array = _EPS.reshape(3, 9)

_JOINT = np.arange(NUM_JOINTS)
#: ``[c, 3 a + b] = eps_abc``: ``columns @ _EPSILON`` holds, per column, the matrix of
#: ``z -> z x c_i`` (rows ``a``, columns ``b``).
_EPSILON = np.ascontiguousarray(LEVI_CIVITA_9.reshape(3, 3, 3).transpose(2, 0, 1).reshape(3, 9))
#: Masks of the table ``[3 i + a, j]``: ``j <= i`` and ``j < i``; of ``[j, a, i]``: ``i < j``.
_FROM = np.repeat((_JOINT[None, :] <= _JOINT[:, None]).astype(float), 3, axis=0)
_AFTER = np.repeat((_JOINT[None, :] < _JOINT[:, None]).astype(float), 3, axis=0)
_BEFORE = (_JOINT[None, None, :] < _JOINT[:, None, None]).astype(float)


def cross_rows(a: Array, b: Array) -> Array:
    """Row-wise ``a x b`` of two (n, 3) arrays (one product with the Levi-Civita symbol)."""
    return (a[:, :, None] * b[:, None, :]).reshape(a.shape[0], 9) @ LEVI_CIVITA_9.T


class ChainHessian(NamedTuple):
    """``d c_i / d q_j`` of the Jacobian columns ``c_i`` of one posture (:func:`chain_hessian`).

    Attributes:
        upper: (30, 10), ``[3 i + a, j] = d c_i[a] / d q_j`` for ``j <= i`` (``j < i`` for the
            angular block), else 0.
        lower: (10, 30), ``[j, 10 a + i] = d c_i[a] / d q_j`` for ``i < j``, else 0; None for
            the angular block (zero there).
    """

    upper: Array
    lower: Array | None

    def contract(self, k: Array) -> Array:
        """``g_j = sum_i k_i . d c_i / d q_j`` (10,) for ``k`` (3, 10) (``k[:, i]`` pairs with
        ``c_i``): the criterion gradients of :mod:`rhubm_qp.criteria`."""
        g: Array = k.T.ravel() @ self.upper
        if self.lower is not None:
            g += self.lower @ k.ravel()
        return g

    def full(self) -> Array:
        """The whole tensor as (10, 10, 3), ``[j, i, a] = d c_i[a] / d q_j`` (for checks)."""
        out = self.upper.reshape(NUM_JOINTS, 3, NUM_JOINTS).transpose(2, 0, 1).copy()
        if self.lower is not None:
            out += self.lower.reshape(NUM_JOINTS, 3, NUM_JOINTS).transpose(0, 2, 1)
        return out


def chain_hessian(axes: Array, columns: Array, strict: bool = False) -> ChainHessian:
    """The derivatives of Jacobian columns at one posture, in the two parts of
    :class:`ChainHessian` (four numpy calls; no transposed copies).

    ``d c_i / d q_j = z_min(i,j) x c_max(i,j)`` for the columns of a point fixed to the chain,
    or a mass-weighted sum of such (Haviland and Corke 2023, eq. 45), and ``z_j x z_i`` for
    ``j < i`` (else 0) for the angular block. Both parts come from one table of every
    ``z_j x c_i``.

    Args:
        axes: Signed joint axes ``z`` (10, 3).
        columns: The columns ``c`` (10, 3) (``axes`` again for the angular block).
        strict: The angular block.
    """
    n = NUM_JOINTS
    table = (columns @ _EPSILON).reshape(3 * n, 3) @ axes.T  # [3 i + a, j] = (z_j x c_i)[a]
    if strict:
        return ChainHessian(table * _AFTER, None)
    lower = (table.reshape(n, 3, n) * _BEFORE).reshape(n, 3 * n)  # [j, 10 a + i] = (z_i x c_j)[a]
    return ChainHessian(table * _FROM, lower)
