"""Is a hand path within the arm's reach for the person's lengths? Checked before tracking.

The arm (upper arm ``D2`` + forearm ``D3``, elbow straight at most, since the elbow cannot
hyper-extend past a few degrees) reaches the wrist centre at most ``L = D2 + D3`` from the
shoulder centre; the palm centre, with the wrist free, at most ``L + D4``. The shoulder itself
moves with the torso, about the lumbar base (the base frame's origin), within the torso's
anatomical ranges (:func:`rhubm_qp.body.anatomical_ranges.anatomical_ranges`: lateral flexion
+-35, flexion -25..80, rotation +-45 deg). A frame is out of reach by

    excess = min over torso postures |p - s(torso)| - reach

where ``p`` is the wrist centre implied by the hand pose (``p_hand + D4 y_hand``) and
``reach = L`` when the orientation is given, and the palm centre with ``reach = L + D4`` for a
position-only path. The minimum is taken over a grid of torso postures, then refined locally
(bounded quasi-Newton on the three torso angles) for the frames the grid finds out of reach,
so a frame is never called unreachable by the grid's coarseness. A frame is out of reach when
its excess is over the tracking tolerance (1 mm by default).

This is a necessary condition only: a frame within it may still be out of reach of the joint
limits (behind the back, say); the tracker then flags it (not converged).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Torso grid points per joint (lateral flexion, flexion, rotation).
GRID = (9, 15, 9)


@dataclass(frozen=True)
class ReachCheck:
    """The reach of each frame.

    Attributes:
        excess: (N,) distance beyond the reach [m] (negative: inside it, by that much).
        reach: The reach [m] (``L`` or ``L + D4``).
        point: ``"wrist"`` (orientation given) or ``"palm"`` (position-only).
        tolerance: [m]: a frame is out of reach when its excess is larger.
    """

    excess: Array
    reach: float
    point: str
    tolerance: float

    @property
    def unreachable(self) -> NDArray[np.bool_]:
        """(N,) True where the frame is out of reach."""
        return self.excess > self.tolerance

    @property
    def first(self) -> int | None:
        """Index of the first frame out of reach, or None."""
        bad = self.unreachable
        return int(np.argmax(bad)) if bad.any() else None


def _torso_shoulders(model: Any, angles: Array) -> Array:
    q = np.zeros((angles.shape[0], 10))
    q[:, :3] = angles
    return np.asarray(model.landmarks(q)["shoulder"], dtype=np.float64)


def check_reach(
    model: Any, poses: Array, *, position_only: bool = False, tolerance: float = 1e-3
) -> ReachCheck:
    """The :class:`ReachCheck` of hand poses (N, 4, 4) for ``model`` (module docstring)."""
    from scipy.optimize import minimize

    from rhubm_qp.body.anatomical_ranges import anatomical_ranges

    subject = model.subject
    arm = float(subject.upper_arm + subject.forearm)
    d4 = float(model.hand_length)
    h = np.asarray(poses, float)
    if position_only:
        points, reach, kind = h[:, :3, 3], arm + d4, "palm"
    else:
        points, reach, kind = h[:, :3, 3] + d4 * h[:, :3, 1], arm, "wrist"
    ranges = anatomical_ranges()
    lower, upper = ranges.lower[:3], ranges.upper[:3]
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(lower, upper, GRID, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    shoulders = _torso_shoulders(model, grid)
    dist = np.linalg.norm(points[:, None, :] - shoulders[None, :, :], axis=2)
    best = np.argmin(dist, axis=1)
    excess = dist[np.arange(points.shape[0]), best] - reach
    for k in np.nonzero(excess > tolerance)[0]:

        def distance(a: Array, p: Array = points[k]) -> float:
            return float(np.linalg.norm(p - _torso_shoulders(model, a[None])[0]))

        res = minimize(
            distance, grid[best[k]], method="L-BFGS-B", bounds=list(zip(lower, upper, strict=True))
        )
        excess[k] = min(excess[k], float(res.fun) - reach)
    return ReachCheck(excess=excess, reach=reach, point=kind, tolerance=float(tolerance))


__all__ = ["ReachCheck", "check_reach"]
