"""Joint angles in the model's convention: a per-frame weighted least-squares fit of the model.

The unknowns are ``q`` (N, 10) [rad]. Frames are independent given their start and are all
solved at once (batched Levenberg-Marquardt, analytic Jacobian from one batched forward
kinematics per iteration: ``d p / d q_i = a_i x (p - o_i)``, ``d R / d q_i = [a_i]_x R`` for the
joints proximal to a point or segment). Per frame the cost is the sum of squares of:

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
64 UE ADL trials (see :mod:`rhubm_qp.datasets.ue_adl`).

**Start and continuity.** Frames start from :func:`~rhubm_qp.mocap.initial.initial_angles`
(measured orientations in the model's sequences, unwrapped in time, the plane of elevation
carried over the hanging-arm singularity); the damping keeps each frame on the branch of its
start, so ``q`` is as continuous as the start, and joints that no residual determines keep the
start value. The result is unwrapped once more.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import FitError
from rhubm_qp.kinematics import dh_frames
from rhubm_qp.model import UpperBodyModel

from .initial import fill_invalid, initial_angles, unwrap_columns

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

TorsoMode = Literal["prior", "fixed"]

#: DH frame index (0..10) of each fitted point and segment (see ``UpperBodyModel``).
_POINT_FRAME = {"shoulder": 4, "elbow": 6, "wrist": 8}
_SEGMENT_FRAME = {"humerus": 6, "forearm": 8, "hand": 10}
#: Columns of each segment's rotation used: forearm only its long axis (module docstring).
_COLUMNS = {"humerus": [0, 1, 2], "forearm": [1], "hand": [0, 1, 2]}
#: Largest Levenberg-Marquardt damping before a frame is given up as converged.
_MAX_DAMPING = 1e6


@dataclass(frozen=True)
class FitTargets:
    """Measured quantities in the model's base frame (NaN where not measured).

    Attributes:
        shoulder: (N, 3) GH centre [m].
        elbow: (N, 3) elbow centre [m].
        wrist: (N, 3) wrist centre [m].
        rotations: ``humerus``, ``forearm``, ``hand`` -> (N, 3, 3) anatomical frames.
        torso: (N, 3) torso angles q1..q3 [rad] measured from the thorax (zeros if unknown).
    """

    shoulder: Array
    elbow: Array
    wrist: Array
    rotations: dict[str, Array]
    torso: Array

    @property
    def n_frames(self) -> int:
        """Number of frames N."""
        return int(self.elbow.shape[0])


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


@dataclass(frozen=True)
class ModelFit:
    """Fitted joint angles and per-frame residuals (NaN where the quantity is not measured).

    Attributes:
        q: (N, 10) joint angles [rad], continuous in time.
        elbow_error, wrist_error, shoulder_error: (N,) |model - measured| [m].
        hand_angle_error, humerus_angle_error: (N,) rotation angle model vs measured [rad].
        forearm_axis_error: (N,) angle between the model's and the measured forearm axis [rad].
        cost: (N,) weighted sum of squared residuals.
        flags: (N,) True where the frame is unreliable (a segment unmeasured, no convergence,
            or flagged by the caller).
        converged: (N,) True where the step fell below tolerance.
        iterations: Iterations run.
        torso_mode: ``"prior"`` or ``"fixed"``.
        weights: The weights used.
    """

    q: Array
    elbow_error: Array
    wrist_error: Array
    shoulder_error: Array
    hand_angle_error: Array
    humerus_angle_error: Array
    forearm_axis_error: Array
    cost: Array
    flags: BoolArray
    converged: BoolArray
    iterations: int
    torso_mode: str
    weights: FitWeights


def rotation_angle(ra: Array, rb: Array) -> Array:
    """Angle [rad] of ``ra^T rb`` for stacks of rotations (N, 3, 3); NaN propagates."""
    cos = (np.einsum("nij,nij->n", ra, rb) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


class _Problem:
    """Residuals and Jacobians of all frames."""

    def __init__(self, model: UpperBodyModel, targets: FitTargets, w: FitWeights) -> None:
        self.model = model
        self.neutral = model.geometry.neutral_frames[:, :3, :3]
        self.w = w
        self.points = {"shoulder": targets.shoulder, "elbow": targets.elbow, "wrist": targets.wrist}
        self.point_weight = {"shoulder": w.shoulder, "elbow": w.position, "wrist": w.position}
        self.rotations = {k: targets.rotations[k] for k in _SEGMENT_FRAME}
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

    def evaluate(self, q: Array, jacobian: bool) -> tuple[Array, Array | None]:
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
        for name, k in _POINT_FRAME.items():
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
        for name, k in _SEGMENT_FRAME.items():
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


def fit_model(
    model: UpperBodyModel,
    targets: FitTargets,
    weights: FitWeights | None = None,
    torso: TorsoMode = "prior",
    flags: BoolArray | None = None,
    max_iter: int = 40,
    tol: float = 1e-7,
) -> ModelFit:
    """Fit the model to measured joint centres and segment frames (module docstring).

    Args:
        model: The subject's model.
        targets: Measurements in the model's base frame.
        weights: Residual weights (default :class:`FitWeights`).
        torso: ``"prior"`` refines q1..q3 with a prior toward ``targets.torso``; ``"fixed"``
            holds them at ``targets.torso``.
        flags: (N,) frames already known to be unreliable (they stay flagged).
        max_iter: Levenberg-Marquardt iterations.
        tol: Step norm [rad] below which a frame counts as converged.

    Raises:
        FitError: Inconsistent shapes, an unknown torso mode, or no frame with a measured
            humerus.
    """
    w = weights or FitWeights()
    n = targets.n_frames
    shapes = {
        "shoulder": (targets.shoulder.shape, (n, 3)),
        "wrist": (targets.wrist.shape, (n, 3)),
        "torso": (targets.torso.shape, (n, 3)),
        **{f"rotations[{k!r}]": (targets.rotations[k].shape, (n, 3, 3)) for k in _SEGMENT_FRAME},
    }
    bad = [f"{k} {got} (expected {want})" for k, (got, want) in shapes.items() if got != want]
    if bad:
        raise FitError("targets have inconsistent shapes: " + "; ".join(bad))
    if torso not in ("prior", "fixed"):
        raise FitError(f"torso must be 'prior' or 'fixed', got {torso!r}")
    if not np.any(np.all(np.isfinite(targets.rotations["humerus"]), axis=(1, 2))):
        raise FitError("no frame has a measured humerus; nothing to fit")
    targets = replace(
        targets, torso=fill_invalid(targets.torso, np.all(np.isfinite(targets.torso), axis=1))
    )
    q, measured = initial_angles(targets)
    problem = _Problem(model, targets, w)
    free = np.ones(10, dtype=bool)
    free[:3] = torso == "prior"
    k = int(free.sum())
    lam = np.full(n, 1e-3)
    converged = np.zeros(n, dtype=bool)
    r, jac = problem.evaluate(q, jacobian=True)
    cost = np.sum(r**2, axis=1)
    iterations = 0
    while iterations < max_iter and not converged.all() and jac is not None:
        iterations += 1
        jf = jac[:, :, free]
        jtj = np.einsum("nri,nrj->nij", jf, jf)
        grad = np.einsum("nri,nr->ni", jf, r)
        damp = lam[:, None] * (np.einsum("nii->ni", jtj) + 1e-9)
        lhs = jtj + damp[:, :, None] * np.eye(k)
        step = np.zeros((n, 10))
        step[:, free] = -np.linalg.solve(lhs, grad[..., None])[..., 0]
        step[converged] = 0.0
        r_new, _ = problem.evaluate(q + step, jacobian=False)
        cost_new = np.sum(r_new**2, axis=1)
        better = cost_new < cost
        q = np.where(better[:, None], q + step, q)
        lam = np.where(better, np.maximum(lam / 3.0, 1e-9), np.minimum(lam * 4.0, _MAX_DAMPING))
        converged |= better & (np.linalg.norm(step, axis=1) < tol)
        converged |= ~better & (lam >= _MAX_DAMPING)
        r, jac = problem.evaluate(q, jacobian=True)
        cost = np.sum(r**2, axis=1)
    centre = 0.5 * (model.lower + model.upper)
    q = unwrap_columns(q, centre)
    return _result(model, q, problem, cost, measured, flags, converged, iterations, torso, w)


def _result(
    model: UpperBodyModel,
    q: Array,
    problem: _Problem,
    cost: Array,
    measured: BoolArray,
    flags: BoolArray | None,
    converged: BoolArray,
    iterations: int,
    torso: str,
    weights: FitWeights,
) -> ModelFit:
    lm = model.landmarks(q)
    rots = model.segment_rotations(q)

    def dist(name: str) -> Array:
        return np.linalg.norm(lm[name] - problem.points[name], axis=1)

    axis_model = rots["forearm"][:, :, 1]
    axis_meas = problem.rotations["forearm"][:, :, 1]
    bad = ~measured | ~converged
    for name in ("shoulder", "elbow", "wrist", "humerus", "forearm", "hand"):
        bad |= ~problem.ok[name]
    if flags is not None:
        bad |= np.asarray(flags, dtype=bool)
    q.setflags(write=False)
    return ModelFit(
        q=q,
        elbow_error=dist("elbow"),
        wrist_error=dist("wrist"),
        shoulder_error=dist("shoulder"),
        hand_angle_error=rotation_angle(rots["hand"], problem.rotations["hand"]),
        humerus_angle_error=rotation_angle(rots["humerus"], problem.rotations["humerus"]),
        forearm_axis_error=np.arccos(np.clip(np.sum(axis_model * axis_meas, axis=1), -1, 1)),
        cost=cost,
        flags=bad,
        converged=converged,
        iterations=iterations,
        torso_mode=torso,
        weights=weights,
    )
