"""A user's own QP terms, written here and nowhere in the package (importable by the tests and,
with ``tests/`` on PYTHONPATH, by ``rhubm-qp evaluate --methods user_terms:elbow_table``).

* :class:`ElbowAwayFromTorso`: a Task, "keep the elbow away from the torso": the elbow centre's
  distance from the torso's long axis pulled toward ``clearance`` [m] (a soft cost).
* :class:`HandAboveTable`: a Limit, "the hand above a table plane": the palm centre's height
  (base frame y, up) kept >= ``height`` [m].
* :func:`elbow_table`: a recipe, the WLN twin (link weights, hard hand task, hard joint limits)
  with both terms added; :func:`baseline` the same without them.
"""

from __future__ import annotations

import numpy as np

from rhubm_qp.body.joints import LANDMARK_FRAME, SEGMENT_FRAME
from rhubm_qp.ik import QPMethod
from rhubm_qp.limits import Constraint, JointPositionLimit, Limit
from rhubm_qp.tasks import HandPoseTask, JointWeightTask, Task

ELBOW = LANDMARK_FRAME["elbow"]
TORSO = SEGMENT_FRAME["torso"]


def torso_axis(kinematics):
    """A point on the torso's long axis (the lumbar base) [m] and its unit direction (up)."""
    g = kinematics.model.geometry
    rotation = kinematics.frames[TORSO, :3, :3] @ g.neutral_frames[TORSO, :3, :3].T
    return kinematics.point(TORSO), rotation[:, 1]


def elbow_distance(kinematics):
    """Distance [m] of the elbow centre from the torso's long axis."""
    origin, up = torso_axis(kinematics)
    r = kinematics.point(ELBOW) - origin
    return float(np.linalg.norm(r - (r @ up) * up))


class ElbowAwayFromTorso(Task):
    """Pull the elbow's distance from the torso axis toward ``clearance`` [m]: the error
    ``e = d(q) - clearance`` (k = 1) with its Jacobian ``dd/dq`` (1, 10) [m/rad]."""

    def __init__(self, clearance: float = 0.4, cost: float = 1.0) -> None:
        super().__init__(cost=[cost])
        self.clearance = float(clearance)

    def error_and_jacobian(self, kinematics, state=None):
        origin, up = torso_axis(kinematics)
        r = kinematics.point(ELBOW) - origin
        along = float(r @ up)
        perpendicular = r - along * up
        distance = float(np.linalg.norm(perpendicular))
        n = perpendicular / distance
        # d r = J_elbow - J_origin; d up = z_j x up for the torso joints (they turn the torso)
        dr = kinematics.point_jacobian(ELBOW) - kinematics.point_jacobian(TORSO)
        dup = np.zeros((3, 10))
        dup[:, :TORSO] = np.cross(kinematics.axes[:TORSO], up).T
        jacobian = n @ dr - along * (n @ dup)  # r_perp . d r_perp / d, with r_perp . up = 0
        return np.array([distance - self.clearance]), jacobian[None, :]


class HandAboveTable(Limit):
    """The palm centre stays at or above ``height`` [m] (base frame y): to first order
    ``y + J_y dq >= height``, i.e. ``-J_y dq <= y - height``."""

    def __init__(self, height: float = 0.0) -> None:
        super().__init__()
        self.height = float(height)

    def inequalities(self, kinematics, dt, state=None):
        return Constraint(
            G=-kinematics.jacobian[1:2].copy(), h=np.array([kinematics.hand[1, 3] - self.height])
        )

    def constraint_values(self, kinematics, state=None):
        return np.array([-kinematics.hand[1, 3]])  # G is its derivative


def _terms(solver: str) -> tuple[list[Task], list[Limit]]:
    hand = HandPoseTask(position_cost=1e3, orientation_cost=float(np.degrees(1.0)), hard=True)
    return [JointWeightTask(weights="link"), hand], [JointPositionLimit()]


def elbow_table(
    clearance: float = 0.4, cost: float = 3.0, table: float = 0.0, solver: str = "daqp"
) -> QPMethod:
    """The WLN twin with :class:`ElbowAwayFromTorso` and :class:`HandAboveTable` added."""
    if not clearance > 0.0:
        raise ValueError(f"clearance must be > 0 m, got {clearance}")
    tasks, limits = _terms(solver)
    tasks.append(ElbowAwayFromTorso(clearance, cost))
    limits.append(HandAboveTable(table))
    return QPMethod(tasks, limits, solver, name="elbow_table")


def baseline(solver: str = "daqp") -> QPMethod:
    """The same QP without the two terms (equal to ``qp_wln``)."""
    tasks, limits = _terms(solver)
    return QPMethod(tasks, limits, solver, name="baseline")
