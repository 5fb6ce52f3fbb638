"""The chain for a batch of postures of *different* people: one geometry per row.

:func:`~rhubm_qp.body.kinematics.dh_frames` batches postures of one person; fitting a posture
prior's IK gains runs every training trial of every person at once, one row per trial and a
frame of each per call. :class:`MultiChain` is the same modified-DH chain with the link
constants, link offsets ``d`` and hand transform stacked per row (equal to the per-person
kinematics to rounding: ``tests/test_human.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import LANDMARK_FRAME, NUM_JOINTS
from rhubm_qp.body.kinematics.batched import geometry_of

Array = NDArray[np.float64]


class MultiChain:
    """The chain of ``B`` rows, row ``b`` with the geometry ``chains[b]`` (a
    :class:`~rhubm_qp.body.geometry.ChainGeometry` or a model).

    Raises:
        ValueError: No rows, or geometries whose joint signs and offsets differ (another chain).
    """

    def __init__(self, chains: Sequence[Any]) -> None:
        geometries = [geometry_of(c) for c in chains]
        if not geometries:
            raise ValueError("MultiChain: no rows")
        first = geometries[0]
        for g in geometries[1:]:
            if not (np.array_equal(g.sign, first.sign) and np.array_equal(g.offset, first.offset)):
                raise ValueError("MultiChain: the rows are not the same chain (signs, offsets)")
        self.rows = len(geometries)
        self.sign, self.offset = first.sign, first.offset
        self.base = np.stack([g.transform_base_to_dh0 for g in geometries])  # (B, 4, 4)
        self.link_fixed = np.stack([g.link_fixed for g in geometries])  # (B, 10, 4, 4)
        self.d = np.stack([g.d for g in geometries])  # (B, 10)
        self.tool = np.stack([g.transform_10_to_hand for g in geometries])  # (B, 4, 4)

    def subset(self, rows: NDArray[np.intp]) -> MultiChain:
        """The chain of the rows ``rows`` (indices into this chain's rows), in that order: the
        same per-row numbers as this chain's (each row's products are its own)."""
        out = object.__new__(MultiChain)
        out.rows = len(rows)
        out.sign, out.offset = self.sign, self.offset
        out.base = self.base[rows]
        out.link_fixed = self.link_fixed[rows]
        out.d = self.d[rows]
        out.tool = self.tool[rows]
        return out

    def frames(self, q: Array) -> Array:
        """DH frames 0..10 (B, 11, 4, 4) of postures (B, 10) [rad] (float, unchecked).

        The links ``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`` of every row and joint are
        built at once (a rotation of the constant part's columns 0-1 and a shift along its
        column 2), then chained by ten batched products: the per-joint work is one product,
        not one product and four column updates (equal to the model's chain to rounding).
        """
        theta = self.offset + self.sign * q
        c, s = np.cos(theta)[:, :, None], np.sin(theta)[:, :, None]
        fixed = self.link_fixed  # (B, 10, 4, 4)
        links = np.empty_like(fixed)
        links[..., 0] = fixed[..., 0] * c + fixed[..., 1] * s
        links[..., 1] = fixed[..., 1] * c - fixed[..., 0] * s
        links[..., 2] = fixed[..., 2]
        links[..., 3] = fixed[..., 3] + self.d[:, :, None] * fixed[..., 2]
        frames = np.empty((q.shape[0], NUM_JOINTS + 1, 4, 4))
        frames[:, 0] = self.base
        for i in range(NUM_JOINTS):  # the chain product, one batched product per joint
            np.matmul(frames[:, i], links[:, i], out=frames[:, i + 1])
        return frames

    def hand_and_jacobian(self, q: Array) -> tuple[Array, Array, Array]:
        """``(hand (B, 4, 4), hand Jacobian (B, 6, 10), frames (B, 11, 4, 4))``."""
        hand, frames = self.hand_and_frames(q)
        return hand, self.jacobian(frames, hand), frames

    def hand_and_frames(self, q: Array) -> tuple[Array, Array]:
        """``(hand (B, 4, 4), frames (B, 11, 4, 4))``: :meth:`hand_and_jacobian` without the
        Jacobian (for a caller that needs it only for some rows: :meth:`jacobian`)."""
        frames = self.frames(q)
        return frames[:, 10] @ self.tool, frames

    def jacobian(self, frames: Array, hand: Array) -> Array:
        """Hand Jacobian (B, 6, 10) from the frames and hand poses of :meth:`hand_and_frames`."""
        return self._jacobian(frames, hand[:, :3, 3], NUM_JOINTS)

    def point_jacobian(self, frames: Array, frame: int) -> Array:
        """Linear Jacobian (B, 3, 10) of the origin of DH frame ``frame`` (a joint centre:
        :data:`~rhubm_qp.body.joints.LANDMARK_FRAME`)."""
        return self._jacobian(frames, frames[:, frame, :3, 3], frame)[:, :3]

    def _jacobian(self, frames: Array, point: Array, moving: int) -> Array:
        axes = frames[:, 1:, :3, 2] * self.sign[None, :, None]
        lever = point[:, None, :] - frames[:, 1:, :3, 3]
        jac = np.zeros((frames.shape[0], 6, NUM_JOINTS))
        a = axes[:, :moving].transpose(0, 2, 1)  # (B, 3, moving)
        r = lever[:, :moving].transpose(0, 2, 1)
        # z x (p - o) by component: np.cross's products and differences, without its copies
        jac[:, 0, :moving] = a[:, 1] * r[:, 2] - a[:, 2] * r[:, 1]
        jac[:, 1, :moving] = a[:, 2] * r[:, 0] - a[:, 0] * r[:, 2]
        jac[:, 2, :moving] = a[:, 0] * r[:, 1] - a[:, 1] * r[:, 0]
        jac[:, 3:, :moving] = a
        return jac


ELBOW_FRAME = LANDMARK_FRAME["elbow"]
SHOULDER_FRAME = LANDMARK_FRAME["shoulder"]

__all__ = ["ELBOW_FRAME", "SHOULDER_FRAME", "MultiChain"]
