"""The chain of one posture in one compiled pass (numba, the ``fast`` extra): :data:`CHAIN`.

:func:`chain` computes what :meth:`PostureKinematics.__call__
<rhubm_qp.body.kinematics.PostureKinematics.__call__>` computes with numpy (module docstring of
:mod:`rhubm_qp.body.kinematics`), the same operations written as scalar loops: the links
``template + cos(theta) C + sin(theta) S``, the frame products, the hand pose and the Jacobian
columns ``[z_i x (p - o_i); z_i]``. Compiled (:func:`rhubm_qp._plumbing.jit.njit`) it costs
about 1 us instead of about 15-45 us for the numpy version's 30 small array calls; without
numba :data:`CHAIN` is None and the record keeps the numpy code. The two agree to rounding
(1e-15: numpy's 4 x 4 products go through BLAS, which may fuse multiply and add), which
``tests/test_kernels.py`` checks, against MuJoCo's Jacobian and finite differences too.
"""

from __future__ import annotations

import math
from typing import Any

from rhubm_qp._plumbing.jit import njit

__all__ = ["CHAIN", "chain"]


def chain(
    q: Any,
    sign: Any,
    offset: Any,
    trig: Any,
    template: Any,
    tool: Any,
    frames: Any,
    hand: Any,
    jac: Any,
) -> None:
    """Frames 1..10 into ``frames`` (11, 4, 4) (``frames[0]``, the base-to-DH0 transform, is
    read), the hand pose into ``hand`` (4, 4) and the Jacobian into ``jac`` (6, 10).

    Args:
        q: The posture [rad] (10,).
        sign, offset: ``theta_i = sign_i q_i + offset_i`` (10,) each.
        trig: The link entries' cosine and sine coefficients (10, 2, 16) (row-major 4 x 4).
        template: The links' constant entries (10, 16).
        tool: DH frame 10 to the hand (4, 4).
    """
    link = [0.0] * 16
    for i in range(10):
        theta = sign[i] * q[i] + offset[i]
        c = math.cos(theta)
        s = math.sin(theta)
        for e in range(16):
            link[e] = (c * trig[i, 0, e] + s * trig[i, 1, e]) + template[i, e]
        for r in range(4):
            f0, f1, f2, f3 = frames[i, r, 0], frames[i, r, 1], frames[i, r, 2], frames[i, r, 3]
            for col in range(4):
                frames[i + 1, r, col] = (
                    f0 * link[col] + f1 * link[4 + col] + f2 * link[8 + col] + f3 * link[12 + col]
                )
    for r in range(4):
        f0, f1, f2, f3 = frames[10, r, 0], frames[10, r, 1], frames[10, r, 2], frames[10, r, 3]
        for col in range(4):
            hand[r, col] = (
                f0 * tool[0, col] + f1 * tool[1, col] + f2 * tool[2, col] + f3 * tool[3, col]
            )
    px, py, pz = hand[0, 3], hand[1, 3], hand[2, 3]
    for i in range(10):
        ax = frames[i + 1, 0, 2] * sign[i]
        ay = frames[i + 1, 1, 2] * sign[i]
        az = frames[i + 1, 2, 2] * sign[i]
        lx = px - frames[i + 1, 0, 3]
        ly = py - frames[i + 1, 1, 3]
        lz = pz - frames[i + 1, 2, 3]
        jac[0, i] = ay * lz - az * ly
        jac[1, i] = az * lx - ax * lz
        jac[2, i] = ax * ly - ay * lx
        jac[3, i] = ax
        jac[4, i] = ay
        jac[5, i] = az


#: :func:`chain` compiled, or None without numba (the numpy code is used then).
CHAIN = njit(chain)
