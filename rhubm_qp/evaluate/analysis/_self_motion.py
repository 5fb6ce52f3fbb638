"""Self-motion of the arm at a fixed hand pose: the null-space integrator behind
:func:`~rhubm_qp.evaluate.analysis.null_space_configurations` (chapter 4).

The equations, the choice of direction and the treatment of joint limits are in the docstring of
:mod:`rhubm_qp.evaluate.analysis.null_space`: :func:`initial_direction` gives the unit direction at
N, :class:`Walker` integrates one branch (predictor along the direction, Newton corrector).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import LANDMARK_FRAME, NUM_JOINTS
from rhubm_qp.body.rotations import pose_error
from rhubm_qp.exceptions import InvalidConfigurationError

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

#: Singular values below this fraction of the largest count as zero (null-space rank).
_RANK_RTOL = 1e-10
# DH frame indices of the joint centres (the chain's facts: rhubm_qp.body.joints)
_ELBOW, _SHOULDER_FRAME, _WRIST_FRAME = (LANDMARK_FRAME[k] for k in ("elbow", "shoulder", "wrist"))
_ARM = slice(3, NUM_JOINTS)  # joints 4-10


def _null_basis(jacobian: Array) -> Array:
    """Orthonormal basis (n, k) of the null space of ``jacobian`` (m, n) (SVD rank)."""
    _, s, vt = np.linalg.svd(jacobian)
    rank = int(np.sum(s > _RANK_RTOL * s[0])) if s.size else 0
    return vt[rank:].T


def _elbow_jacobian(kinematics: PostureKinematics) -> Array:
    """Linear Jacobian (3, 10) of the elbow centre: joints 1-6 move it, 7-10 do not."""
    elbow = kinematics.frames[_ELBOW, :3, 3]
    jac = np.zeros((3, NUM_JOINTS))
    lever = elbow - kinematics.origins[:_ELBOW]
    jac[:, :_ELBOW] = np.cross(kinematics.axes[:_ELBOW], lever).T
    return jac


def _swivel(kinematics: PostureKinematics) -> Array:
    """Unnormalised swivel direction (10,) at the posture ``kinematics`` holds (torso fixed)."""
    frames = kinematics.frames
    shoulder, elbow = frames[_SHOULDER_FRAME, :3, 3], frames[_ELBOW, :3, 3]
    axis = frames[_WRIST_FRAME, :3, 3] - shoulder
    axis = axis / np.linalg.norm(axis)
    velocity = np.cross(axis, elbow - shoulder)
    basis = _null_basis(kinematics.jacobian[:, _ARM])
    out = np.zeros(NUM_JOINTS)
    out[_ARM] = basis @ (basis.T @ (_elbow_jacobian(kinematics)[:, _ARM].T @ velocity))
    return out


def initial_direction(kinematics: PostureKinematics, q: Array, direction: Any) -> Array:
    """Unit null-space direction (10,) at N, signed toward the C, D, E side."""
    kinematics(q)
    if isinstance(direction, str):
        if direction == "swivel":
            d = _swivel(kinematics)
        elif direction == "null":
            basis = _null_basis(kinematics.jacobian)
            d = basis[:, 0] if basis.shape[1] else np.zeros(NUM_JOINTS)
        else:
            raise InvalidConfigurationError(
                f"direction: expected 'swivel', 'null' or a joint-space vector (10,), "
                f"got {direction!r}"
            )
        if (_elbow_jacobian(kinematics) @ d)[1] < 0.0:  # the elbow rises on the C, D, E side
            d = -d
    else:
        z = np.asarray(direction, dtype=float)
        if z.shape != (NUM_JOINTS,) or not np.all(np.isfinite(z)):
            raise InvalidConfigurationError(
                f"direction: expected 'swivel', 'null' or 10 finite numbers, got shape {z.shape}"
            )
        basis = _null_basis(kinematics.jacobian)
        d = basis @ (basis.T @ z)
    norm = float(np.linalg.norm(d))
    if not norm > 1e-9:
        raise InvalidConfigurationError(
            f"direction {direction if isinstance(direction, str) else 'vector'!r}: no null-space "
            "motion at this posture (a straight elbow has no swivel; a vector may be "
            "orthogonal to the null space); try direction='null'"
        )
    return d / norm


class Walker:
    """Integrates one branch of the self-motion (predictor along d, Newton corrector)."""

    def __init__(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        target: Array,
        direction: Any,
        respect_limits: bool,
        tol: float,
        max_newton: int,
    ) -> None:
        self.kinematics = kinematics
        self.target = target
        self.swivel = isinstance(direction, str) and direction == "swivel"
        self.lower, self.upper = model.lower, model.upper
        self.respect_limits = respect_limits
        self.tol = float(tol)
        self.max_newton = int(max_newton)
        self.names = model.joint_names

    def branch(
        self, q0: Array, d0: Array, count: int, spacing: float, substep: float
    ) -> tuple[list[tuple[Array, float, bool]], str]:
        """Up to ``count`` configurations ``(q, path length, stopped_at_limit)`` and a message."""
        out: list[tuple[Array, float, bool]] = []
        q, d_prev, travelled = q0.copy(), d0, 0.0
        while len(out) < count:
            goal = spacing * (len(out) + 1)
            h = min(substep, goal - travelled)
            d = self._direction(q, d_prev)
            if d is None:
                return out, f"the null-space direction vanished after {travelled:.3f} rad"
            q_new = self._correct(q + h * d)
            if q_new is None:
                return out, f"the hand pose could not be held after {travelled:.3f} rad"
            bad = self._limit_violation(q, q_new)
            if bad:
                if travelled > (out[-1][1] if out else 0.0):
                    out.append((q, travelled, True))
                return out, f"stopped at the limit of {bad} after {travelled:.3f} rad"
            q, d_prev, travelled = q_new, d, travelled + h
            if travelled >= goal - 1e-12:
                out.append((q.copy(), goal, False))
                travelled = goal
        return out, ""

    def _direction(self, q: Array, d_prev: Array) -> Array | None:
        kinematics = self.kinematics.at(q)
        if self.swivel:
            d = _swivel(kinematics)
        else:
            basis = _null_basis(kinematics.jacobian)
            d = basis @ (basis.T @ d_prev)
        norm = float(np.linalg.norm(d))
        if not norm > 1e-9:
            return None
        d = d / norm
        return -d if float(d @ d_prev) < 0.0 else d

    def _correct(self, q: Array) -> Array | None:
        """Newton corrections back onto the target hand pose; None if they do not converge."""
        q = q.copy()
        for _ in range(self.max_newton + 1):
            hand, jacobian = self.kinematics(q)
            error = pose_error(hand, self.target)
            if float(error.position_error) <= self.tol and float(error.angle_error) <= self.tol:
                return q
            moving = _ARM if self.swivel else slice(None)  # the swivel holds the torso
            q[moving] += np.linalg.lstsq(jacobian[:, moving], error.error6, rcond=None)[0]
        return None

    def _limit_violation(self, q: Array, q_new: Array) -> str:
        """Name of the first joint ``q -> q_new`` moves outside (or further outside) its limits."""
        if not self.respect_limits:
            return ""
        out = ((q_new < self.lower) & (q_new < q)) | ((q_new > self.upper) & (q_new > q))
        return self.names[int(np.argmax(out))] if np.any(out) else ""


__all__ = ["Walker", "initial_direction"]
