"""Joint angles in the model's convention: a per-frame weighted least-squares fit of the model.

The residuals and their weights are those of :mod:`~rhubm_qp.datasets.mocap.residuals`. Frames are
independent given their start and are solved together (batched Levenberg-Marquardt); each
iteration computes only the frames not yet converged (the same per-frame arithmetic, to
rounding: 1e-8 rad), so the last iterations, which move a few frames, cost a few frames. On the
shipped trials that makes the fit 2.8x faster than iterating every frame to the end.

**Start and continuity.** Frames start from :func:`~rhubm_qp.datasets.mocap.initial.initial_angles`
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

from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.exceptions import FitError

from .initial import fill_invalid, initial_angles, unwrap_columns
from .residuals import SEGMENT_FRAME, FitResiduals, FitWeights
from .targets import FitTargets

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

TorsoMode = Literal["prior", "fixed"]

#: Largest Levenberg-Marquardt damping before a frame is given up as converged.
_MAX_DAMPING = 1e6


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


#: Frames fitted together (the Levenberg-Marquardt arrays are O(chunk); results do not depend
#: on it: frames are independent).
FIT_CHUNK_FRAMES = 4096


def rotation_angle(ra: Array, rb: Array) -> Array:
    """Angle [rad] of ``ra^T rb`` for stacks of rotations (N, 3, 3); NaN propagates."""
    cos = (np.einsum("nij,nij->n", ra, rb) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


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
        **{f"rotations[{k!r}]": (targets.rotations[k].shape, (n, 3, 3)) for k in SEGMENT_FRAME},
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
    problem = FitResiduals(model, targets, w)
    free = np.ones(10, dtype=bool)
    free[:3] = torso == "prior"
    cost = np.empty(n)
    converged = np.zeros(n, dtype=bool)
    iterations = 0
    # Frames are independent: the Levenberg-Marquardt iterations run on chunks of frames, so
    # that the Jacobians (FIT_CHUNK_FRAMES x R x 10) and their products stay O(chunk) in
    # memory whatever the trial's length (a 100k-frame trial held them all: 2.8 GB).
    for first in range(0, n, FIT_CHUNK_FRAMES):
        rows = np.arange(first, min(n, first + FIT_CHUNK_FRAMES))
        sub = problem.subset(rows) if rows.size < n else problem
        q[rows], cost[rows], converged[rows], used = _levenberg_marquardt(
            sub, q[rows], free, max_iter, tol
        )
        iterations = max(iterations, used)
    centre = 0.5 * (model.lower + model.upper)
    q = unwrap_columns(q, centre)
    _check_bounded(q)
    return _result(model, q, problem, cost, measured, flags, converged, iterations, torso, w)


#: The largest fitted angle [rad] that is a posture: beyond it a joint has turned on without
#: end (continuous in time, :func:`unwrap_columns`), because the markers of a segment do not
#: follow it; the same 4 pi past which the package takes angles for degrees.
MAX_FITTED_ANGLE = 4.0 * np.pi


def _check_bounded(q: Array) -> None:
    """Refuse fitted angles that turned on without end (:data:`MAX_FITTED_ANGLE`).

    Raises:
        FitError: Naming the joint, its largest angle and the likely cause.
    """
    with np.errstate(invalid="ignore"):
        worst = np.nanmax(np.abs(q), axis=0) if q.size else np.zeros(0)
    bad = np.flatnonzero(worst > MAX_FITTED_ANGLE)
    if bad.size:
        from rhubm_qp.body.joints import JOINT_NAMES

        j = int(bad[np.argmax(worst[bad])])
        raise FitError(
            f"the fitted {JOINT_NAMES[j]} turns on to {worst[j]:.1f} rad (more than two turns "
            "each way): the markers of a segment do not follow the arm (a frozen, swapped or "
            "misplaced cluster?)"
        )


def _levenberg_marquardt(
    problem: FitResiduals, q: Array, free: BoolArray, max_iter: int, tol: float
) -> tuple[Array, Array, BoolArray, int]:
    """Damped Gauss-Newton per frame on ``problem``'s frames from ``q`` (N, 10): the fitted
    q, the cost per frame, which frames converged, and the iterations run."""
    n = q.shape[0]
    q = q.copy()
    k = int(free.sum())
    lam = np.full(n, 1e-3)
    converged = np.zeros(n, dtype=bool)
    r, jac = problem.evaluate(q, jacobian=True)
    assert jac is not None
    cost = np.sum(r**2, axis=1)
    # Only the frames still iterating are computed (frames are independent): the same
    # per-frame arithmetic as iterating all, at the cost of the frames left.
    active = np.arange(n)
    iterations = 0
    while iterations < max_iter and active.size:
        iterations += 1
        jf = jac[active][:, :, free]
        ra = r[active]
        jtj = np.einsum("nri,nrj->nij", jf, jf)
        grad = np.einsum("nri,nr->ni", jf, ra)
        damp = lam[active, None] * (np.einsum("nii->ni", jtj) + 1e-9)
        lhs = jtj + damp[:, :, None] * np.eye(k)
        step = np.zeros((active.size, 10))
        step[:, free] = -np.linalg.solve(lhs, grad[..., None])[..., 0]
        sub = problem.subset(active)
        trial = q[active] + step
        r_new, _ = sub.evaluate(trial, jacobian=False)
        cost_new = np.sum(r_new**2, axis=1)
        better = cost_new < cost[active]
        lam_a = lam[active]
        lam[active] = np.where(
            better, np.maximum(lam_a / 3.0, 1e-9), np.minimum(lam_a * 4.0, _MAX_DAMPING)
        )
        done = (better & (np.linalg.norm(step, axis=1) < tol)) | (
            ~better & (lam[active] >= _MAX_DAMPING)
        )
        moved = active[better]
        q[moved] = trial[better]
        r[moved], cost[moved] = r_new[better], cost_new[better]
        converged[active[done]] = True
        again = better & ~done  # moved and still iterating: a new Jacobian
        if again.any():
            rows = active[again]
            _, jac_rows = problem.subset(rows).evaluate(q[rows], jacobian=True)
            assert jac_rows is not None
            jac[rows] = jac_rows
        active = active[~done]
    return q, cost, converged, iterations


def _result(
    model: UpperBodyModel,
    q: Array,
    problem: FitResiduals,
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
