"""The chain's forward kinematics and hand Jacobian for batches of postures (the model's
methods; see :mod:`rhubm_qp.body.kinematics`), on the chain's geometry record."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.geometry import ChainGeometry, chain_frames
from rhubm_qp.body.joints import NUM_JOINTS

Array = NDArray[np.float64]

#: Below this many postures the batched chain builds all link matrices at once (faster).
_SMALL_BATCH = 16


def geometry_of(chain: ChainGeometry | Any) -> ChainGeometry:
    """``chain`` if it is a :class:`~rhubm_qp.body.geometry.ChainGeometry`, else its ``geometry``
    (a model): the kinematic functions take either."""
    return chain if isinstance(chain, ChainGeometry) else chain.geometry


def dh_frames(chain: ChainGeometry | Any, q: Array) -> Array:
    """Base-frame poses of DH frames 0..10, (N, 11, 4, 4), for validated postures (N, 10).

    ``chain``: the geometry record (or a model, whose ``geometry`` is used). No input
    validation: ``q`` must be a finite float (N, 10) array [rad] (the model's methods check).

    Each link is ``RotX(alpha) TransX(a)`` (constant, a batched product with a 4x4) followed
    by ``RotZ(theta) TransZ(d)``, applied as a rotation of columns 0-1 and a shift along
    column 2: cheaper than building and multiplying N x 10 full 4x4 matrices.
    """
    geometry = geometry_of(chain)
    n = q.shape[0]
    if n < _SMALL_BATCH:
        return chain_frames(geometry, q)
    theta = geometry.offset + geometry.sign * q  # (N, 10)
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    frames = np.empty((n, NUM_JOINTS + 1, 4, 4))
    frames[:, 0] = geometry.transform_base_to_dh0
    current = frames[:, 0]
    for i in range(NUM_JOINTS):  # a loop over joints, not frames
        fixed = current @ geometry.link_fixed[i]
        c, s = cos_t[:, i, None], sin_t[:, i, None]
        out = frames[:, i + 1]
        out[:, :, 0] = fixed[:, :, 0] * c + fixed[:, :, 1] * s
        out[:, :, 1] = fixed[:, :, 1] * c - fixed[:, :, 0] * s
        out[:, :, 2] = fixed[:, :, 2]
        out[:, :, 3] = fixed[:, :, 3] + geometry.d[i] * fixed[:, :, 2]
        current = out
    return frames


def hand_jacobian(chain: ChainGeometry | Any, q: Array, frames: Array | None = None) -> Array:
    """Geometric hand Jacobian (N, 6, 10) for validated postures (N, 10) (module docstring of
    :mod:`rhubm_qp.body.kinematics`); ``frames``: their DH frames if the caller has them."""
    geometry = geometry_of(chain)
    if frames is None:
        frames = dh_frames(geometry, q)
    f10 = frames[:, 10]
    hand = f10[:, :3, :3] @ geometry.transform_10_to_hand[:3, 3] + f10[:, :3, 3]  # (N, 3)
    axes = frames[:, 1:, :3, 2] * geometry.sign[None, :, None]  # (N, 10, 3)
    r = hand[:, None, :] - frames[:, 1:, :3, 3]
    jac = np.empty((q.shape[0], 6, NUM_JOINTS))
    ax, ay, az = axes[..., 0], axes[..., 1], axes[..., 2]
    rx, ry, rz = r[..., 0], r[..., 1], r[..., 2]
    jac[:, 0] = ay * rz - az * ry
    jac[:, 1] = az * rx - ax * rz
    jac[:, 2] = ax * ry - ay * rx
    jac[:, 3] = ax
    jac[:, 4] = ay
    jac[:, 5] = az
    return jac
