"""The result of :func:`rhubm_qp.ik.track`, and its per-point weight rows and summary."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS

Array = NDArray[np.float64]

__all__ = ["TrackResult", "summary", "weight_rows"]


@dataclass(frozen=True, eq=False)
class TrackResult:
    """The joint trajectory that tracks a hand trajectory of N points.

    Attributes:
        q: Joint angles at each point [rad], (N, 10).
        converged: Within both tolerances at exit, (N,).
        position_error: Remaining palm-centre error at exit [m], (N,).
        angle_error: Remaining hand rotation error at exit [rad], (N,).
        iterations: Steps taken at each point, (N,) int (0: the point was already met).
        weights: Weight components (link, joint_limit, gradient) of the last step taken at or
            before each point, (N, 3, 10); NaN for methods without weights and before the
            first step.
        flags: Points to look at: not converged, a failed step, or a fallback step, (N,).
        damped: Some step at the point used damping (near-singular Jacobian), (N,).
        outside_limits: The posture at exit is outside the model's joint limits, (N,).
        status: Per point, a :class:`~rhubm_qp.ik.Status` (a ``str``): ``"ok"``, ``"damped"``,
            ``"not_converged"``, a method's fallback status (``"qp_failed_fallback"``, ...) or
            ``"step_failed"`` (the reason in :attr:`errors`).
        phase: Phase name per point (None without a schedule).
        criterion: Dominant criterion per point (None without a schedule or in a "none" phase).
        method: The method's name.
        schedule: The schedule's name, or None.
        start_violations: Joints of ``q0`` outside the limits (messages), empty if none.
        messages: A human-readable summary (start violations, counts of flagged points).
        errors: Per point, why its step failed (the method's error message), "" where none.
    """

    q: Array
    converged: NDArray[np.bool_]
    position_error: Array
    angle_error: Array
    iterations: NDArray[np.int64]
    weights: Array
    flags: NDArray[np.bool_]
    damped: NDArray[np.bool_]
    outside_limits: NDArray[np.bool_]
    status: tuple[str, ...]
    phase: tuple[str | None, ...]
    criterion: tuple[str | None, ...]
    method: str
    schedule: str | None
    start_violations: tuple[str, ...]
    messages: tuple[str, ...]
    errors: tuple[str, ...] = ()

    @property
    def n_frames(self) -> int:
        """Number of trajectory points."""
        return int(self.q.shape[0])

    @property
    def all_converged(self) -> bool:
        """True if every point met both tolerances."""
        return bool(np.all(self.converged))


def weight_rows(components: Any) -> Array:
    """(3, 10) rows link, joint_limit, gradient of a WeightComponents.

    NaN for a part that does not enter ``W``: all three for None (LN), the joint-limit part if
    ``A = 0``, the gradient part if ``B = 0`` (plain WLN has both zero).
    """
    rows = np.full((3, NUM_JOINTS), np.nan)
    if components is not None:
        rows[0] = components.link
        if components.A != 0.0:
            rows[1] = components.joint_limit
        if components.B != 0.0:
            rows[2] = components.gradient
    return rows


def summary(
    violations: tuple[str, ...],
    flags: NDArray[np.bool_],
    converged: NDArray[np.bool_],
    damped: NDArray[np.bool_],
    outside: NDArray[np.bool_],
    fallback: NDArray[np.bool_],
    failed: NDArray[np.bool_],
    n: int,
    restarted: NDArray[np.bool_] | None = None,
) -> tuple[str, ...]:
    """The messages of :attr:`TrackResult.messages`: start violations and flagged-point counts."""
    out = []
    if violations:
        out.append("q0 outside the joint limits: " + "; ".join(violations))
    for mask, what in (
        (~converged, "did not converge"),
        (failed, "had a failed step"),
        (fallback, "used a fallback step"),
        (damped, "used damping"),
        (outside, "end outside the joint limits"),
        (restarted, "were restarted from another posture (the posture jumps)"),
    ):
        if mask is None:
            continue
        count = int(np.count_nonzero(mask))
        if count:
            first = int(np.argmax(mask))
            out.append(f"{count} of {n} points {what} (first: point {first})")
    if not np.any(flags):
        out.append(f"all {n} points converged")
    return tuple(out)
