"""The chain's forward kinematics and hand Jacobian for batches of postures (the model's
methods; see :mod:`rhubm_qp.kinematics`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.joints import NUM_JOINTS

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel

Array = NDArray[np.float64]

#: Below this many postures the batched chain builds all link matrices at once (faster).
_SMALL_BATCH = 16


def dh_frames(model: UpperBodyModel, q: Array) -> Array:
    """Base-frame poses of DH frames 0..10, (N, 11, 4, 4), for validated postures (N, 10).

    Each link is ``RotX(alpha) TransX(a)`` (constant, a batched product with a 4x4) followed
    by ``RotZ(theta) TransZ(d)``, applied as a rotation of columns 0-1 and a shift along
    column 2: cheaper than building and multiplying N x 10 full 4x4 matrices.
    """
    n = q.shape[0]
    if n < _SMALL_BATCH:
        return _dh_frames_small(model, q)
    theta = model.offset + model.sign * q  # (N, 10)
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    frames = np.empty((n, NUM_JOINTS + 1, 4, 4))
    frames[:, 0] = model.transform_base_to_dh0
    current = frames[:, 0]
    for i in range(NUM_JOINTS):  # a loop over joints, not frames
        fixed = current @ model._link_fixed[i]
        c, s = cos_t[:, i, None], sin_t[:, i, None]
        out = frames[:, i + 1]
        out[:, :, 0] = fixed[:, :, 0] * c + fixed[:, :, 1] * s
        out[:, :, 1] = fixed[:, :, 1] * c - fixed[:, :, 0] * s
        out[:, :, 2] = fixed[:, :, 2]
        out[:, :, 3] = fixed[:, :, 3] + model.d[i] * fixed[:, :, 2]
        current = out
    return frames


def _dh_frames_small(model: UpperBodyModel, q: Array) -> Array:
    """:func:`dh_frames` for a few postures: all ten link matrices built at once, then ten
    small products."""
    n = q.shape[0]
    theta = model.offset + model.sign * q
    link = np.empty((n, NUM_JOINTS, 4, 4))
    link[:] = model._link_template
    ct, st = np.cos(theta), np.sin(theta)
    link[..., 0, 0] = ct
    link[..., 0, 1] = -st
    link[..., 1, 0] = st * model._cos_alpha
    link[..., 1, 1] = ct * model._cos_alpha
    link[..., 2, 0] = st * model._sin_alpha
    link[..., 2, 1] = ct * model._sin_alpha
    frames = np.empty((n, NUM_JOINTS + 1, 4, 4))
    frames[:, 0] = model.transform_base_to_dh0
    for i in range(NUM_JOINTS):
        np.matmul(frames[:, i], link[:, i], out=frames[:, i + 1])
    return frames


def hand_jacobian(model: UpperBodyModel, q: Array, frames: Array | None = None) -> Array:
    """Geometric hand Jacobian (N, 6, 10) for validated postures (N, 10) (module docstring)."""
    if frames is None:
        frames = dh_frames(model, q)
    f10 = frames[:, 10]
    hand = f10[:, :3, :3] @ model.transform_10_to_hand[:3, 3] + f10[:, :3, 3]  # (N, 3)
    axes = frames[:, 1:, :3, 2] * model.sign[None, :, None]  # (N, 10, 3)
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
