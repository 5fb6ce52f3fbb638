"""What the model fit minimises: per-frame residuals, their weights and their Jacobian.

The unknowns are ``q`` (N, 10) [rad]; per frame the cost is the sum of squares of the residuals
below, with the analytic Jacobian from one batched forward kinematics per evaluation:
``d p / d q_i = a_i x (p - o_i)``, ``d R / d q_i = [a_i]_x R`` for the joints proximal to a
point or segment.

=========================  =========================================================  ==========
residual                   definition                                                 weight
=========================  =========================================================  ==========
segment vectors            ``(E - S)_model - (E - GH)_meas`` and                      ``relative``
                           ``(W - E)_model - (W - E)_meas`` [m]
elbow, wrist position      ``p_model - p_meas`` [m]                                   ``position``
shoulder position          model shoulder - measured GH centre [m]                    ``shoulder``
humerus, hand orientation  ``(R_model - R_meas) / sqrt(2)`` (chordal: the rotation    ``L`` [m/rad]
                           angle for small errors)
forearm long axis          ``y_model - y_meas`` (the forearm cluster's twist is not   ``L`` [m/rad]
                           used: it follows pronation only in part)
torso prior                ``q[0:3] - q_torso_meas`` [rad]                            [m/rad]
=========================  =========================================================  ==========

**Why segment vectors weigh most.** The model has no shoulder girdle: its shoulder can move only
by turning the torso about the lumbar base, while the measured GH centre rises and moves
forward with the scapula by 2-6 cm. Fitting absolute positions makes the arm angles absorb that
displacement (a 5 cm girdle elevation bends the fitted elbow by 10 degrees); fitting each
segment's own vector keeps the arm angles those of the measured arm, and the absolute shoulder
term lets the torso joints (with a weak prior toward the measured thorax angles) carry the
shoulder toward the measured GH. The absolute elbow/wrist term is kept small. Measured on the
64 UE ADL trials (see :mod:`rhubm_qp.datasets.ue_adl.view`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import LANDMARK_FRAME
from rhubm_qp.body.joints import SEGMENT_FRAME as CHAIN_SEGMENT_FRAME
from rhubm_qp.body.kinematics import dh_frames
from rhubm_qp.body.model import UpperBodyModel

from .targets import FitTargets

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: DH frame index (0..10) of each fitted point and segment (the chain's facts in
#: :mod:`rhubm_qp.body.joints`).
POINT_FRAME = dict(LANDMARK_FRAME)
SEGMENT_FRAME = {name: CHAIN_SEGMENT_FRAME[name] for name in ("humerus", "forearm", "hand")}
#: Columns of each segment's rotation used: forearm only its long axis (module docstring).
_COLUMNS = {"humerus": [0, 1, 2], "forearm": [1], "hand": [0, 1, 2]}


@dataclass(frozen=True)
class FitWeights:
    """Weights of the residuals (module docstring); orientation weights are [m/rad]."""

    relative: float = 1.0
    position: float = 0.1
    shoulder: float = 1.0
    humerus: float = 0.05
    forearm: float = 0.05
    hand: float = 0.05
    torso: float = 0.05


class FitResiduals:
    """Residuals (module docstring) and their Jacobians, all frames at once."""

    def __init__(self, model: UpperBodyModel, targets: FitTargets, w: FitWeights) -> None:
        self.model = model
        self.targets = targets
        self.neutral = model.geometry.neutral_frames[:, :3, :3]
        self.w = w
        self.points = {"shoulder": targets.shoulder, "elbow": targets.elbow, "wrist": targets.wrist}
        self.point_weight = {"shoulder": w.shoulder, "elbow": w.position, "wrist": w.position}
        self.rotations = {k: targets.rotations[k] for k in SEGMENT_FRAME}
        self.ok = {k: np.all(np.isfinite(v), axis=1) for k, v in self.points.items()}
        self.ok |= {k: np.all(np.isfinite(v), axis=(1, 2)) for k, v in self.rotations.items()}
        self.vectors = [
            (dist, prox, targets_d - targets_p)
            for dist, prox, targets_d, targets_p in (
                ("elbow", "shoulder", targets.elbow, targets.shoulder),
                ("wrist", "elbow", targets.wrist, targets.elbow),
            )
        ]
        self.torso_target = targets.torso

    def subset(self, rows: NDArray[np.int64]) -> FitResiduals:
        """The same residuals for some frames only (frames are independent)."""
        t = self.targets
        return FitResiduals(
            self.model,
            FitTargets(
                shoulder=t.shoulder[rows],
                elbow=t.elbow[rows],
                wrist=t.wrist[rows],
                rotations={k: v[rows] for k, v in t.rotations.items()},
                torso=t.torso[rows],
            ),
            self.w,
        )

    def evaluate(self, q: Array, jacobian: bool) -> tuple[Array, Array | None]:
        """Residuals (N, R) at ``q`` (N, 10) and, if asked, their Jacobian (N, R, 10)."""
        n = q.shape[0]
        frames = dh_frames(self.model.geometry, q)
        axes = frames[:, 1:, :3, 2] * self.model.sign[None, :, None]  # (N, 10, 3)
        origins = frames[:, 1:, :3, 3]
        res: list[Array] = []
        jac: list[Array] = []

        def add(ok: BoolArray, weight: float, r: Array, j: Array | None) -> None:
            res.append(np.where(ok[:, None], weight * r, 0.0))
            if jacobian and j is not None:
                jac.append(np.where(ok[:, None, None], weight * j, 0.0))

        pos, col = {}, {}
        for name, k in POINT_FRAME.items():
            pos[name] = frames[:, k, :3, 3]
            c = np.cross(axes, pos[name][:, None, :] - origins)  # (N, 10, 3)
            c[:, k:] = 0.0
            col[name] = c.transpose(0, 2, 1)  # (N, 3, 10)
        for dist, prox, vec in self.vectors:
            ok = np.all(np.isfinite(vec), axis=1)
            add(
                ok,
                self.w.relative,
                (pos[dist] - pos[prox]) - np.nan_to_num(vec),
                col[dist] - col[prox],
            )
        for name, target in self.points.items():
            add(
                self.ok[name], self.point_weight[name], pos[name] - np.nan_to_num(target), col[name]
            )
        for name, k in SEGMENT_FRAME.items():
            rot = frames[:, k, :3, :3] @ self.neutral[k].T
            used = _COLUMNS[name]
            scale = getattr(self.w, name) / (np.sqrt(2.0) if len(used) == 3 else 1.0)
            diff = (rot - np.nan_to_num(self.rotations[name]))[:, :, used]  # (N, 3, C)
            d_rot = None
            if jacobian:
                rcols = rot.transpose(0, 2, 1)[:, None, used, :]  # (N, 1, C, 3)
                d = np.cross(axes[:, :, None, :], rcols)  # (N, 10, C, 3): d R[:, c] / d q
                d[:, k:] = 0.0
                d_rot = d.transpose(0, 3, 2, 1).reshape(n, 3 * len(used), 10)
            add(self.ok[name], scale, diff.reshape(n, -1), d_rot)
        jt = np.zeros((n, 3, 10))
        jt[:, [0, 1, 2], [0, 1, 2]] = 1.0
        add(np.ones(n, dtype=bool), self.w.torso, q[:, :3] - self.torso_target, jt)
        r = np.concatenate(res, axis=1)
        return r, (np.concatenate(jac, axis=1) if jacobian else None)
