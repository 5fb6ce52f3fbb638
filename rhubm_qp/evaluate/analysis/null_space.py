"""Arm configurations that keep the hand pose: self-motion through the null space (chapter 4).

At a posture ``q_N`` (the natural pose N, e.g. a measured frame) the hand pose ``T_N`` is held
and the arm moves through the null space of the 6 x 10 hand Jacobian ``J`` to either side of N:
``A, B`` on one side and ``C, D, E`` on the other (Tables 4.1-4.4; the counts and the spacing
are arguments). The path is integrated as

    dq/ds = d(q),   d = N(q) z / |N(q) z|,   N(q) = I - J^+ J

with ``s`` the path length in joint space [rad] (predictor steps of at most ``substep``), and
every step is projected back onto the hand pose by Newton corrections
``q <- q + J^+ e(q)``, ``e = [p_N - p; log(R_N R^T)]`` (eqs. 3.2-3.8), until
``|p - p_N| <= tol`` [m] and the rotation angle ``<= tol`` [rad]. The correction is the least-norm
step, orthogonal to the null space, so it does not undo the self-motion (with the swivel, the
least-norm step of the arm joints alone, so that the torso stays where it is).

The direction ``z``:

* ``"swivel"`` (default): the torso is held and the 7-joint arm (joints 4-10) rotates the elbow
  about the shoulder-wrist line: the null space of the arm's 6 x 7 Jacobian (one-dimensional
  away from singular postures), picked out by the elbow's velocity ``v = a x (e - s)``,
  ``a = (w - s) / |w - s|`` (shoulder ``s``, elbow ``e``, wrist ``w``):
  ``d_arm = N_arm N_arm^T J_elbow^T v``. This is the classic swivel (elbow-circle) motion.
* ``"null"``: the first basis vector of the 10-joint null space at N (from the SVD of ``J``),
  continued smoothly by ``d = N(q) d_prev``; the torso takes part.
* a joint-space vector (10,): its projection ``N(q_N) z`` at N, continued like ``"null"``.

Sides: for ``"swivel"`` and ``"null"`` the C, D, E side is the one on which the elbow rises at N
(the dissertation's E is "in proximity to the horizontal plane"); A, B is the side on which it
drops. For a given vector, C, D, E lie along ``+z``. Labels run ``A, B, N, C, D, E`` for the
default counts (A farthest on its side); other counts continue the alphabet, skipping ``N``.

Joint limits: a step that would move a joint outside ``[lower, upper]`` (or a joint already
outside further out) ends that branch; the last feasible posture (within one substep of the
limit) becomes the branch's last configuration, flagged in ``stopped_at_limit``, and the
configurations beyond it are left out; ``messages`` names the joint.
"""

from __future__ import annotations

import math
import string
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.rotations import pose_error
from rhubm_qp.body.validation import as_configuration
from rhubm_qp.criteria import CRITERIA, Criterion, CriterionContext, get_criterion
from rhubm_qp.evaluate.analysis._self_motion import Walker, initial_direction
from rhubm_qp.exceptions import InvalidConfigurationError

if TYPE_CHECKING:
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]
Direction = Literal["swivel", "null"]


@dataclass(frozen=True)
class NullSpaceConfigurations:
    """Configurations with the same hand pose and the criteria at each (Tables 4.1-4.4).

    Attributes:
        labels: Configuration names, in path order (``"A", "B", "N", "C", "D", "E"``).
        q: Joint angles [rad], (K, 10).
        distance: Signed joint-space path length from N [rad], (K,) (negative: A, B side).
        criteria: Criterion name -> value at each configuration, (K,).
        position_drift: Palm-centre distance from N's [m], (K,).
        angle_drift: Hand rotation angle from N's [rad], (K,).
        stopped_at_limit: True for a branch's last configuration where a joint limit ended it.
        elbow: Elbow centre in the base frame [m], (K, 3).
        context: The criterion context used (direction of motion, payload).
        messages: Why a branch ended early, if it did.
    """

    labels: tuple[str, ...]
    q: Array
    distance: Array
    criteria: Mapping[str, Array]
    position_drift: Array
    angle_drift: Array
    stopped_at_limit: NDArray[np.bool_]
    elbow: Array
    context: CriterionContext
    messages: tuple[str, ...] = ()

    @property
    def hand_drift(self) -> Array:
        """``max(position_drift [m], angle_drift [rad])`` per configuration, (K,)."""
        return np.maximum(self.position_drift, self.angle_drift)

    def index(self, label: str) -> int:
        """Row of the configuration called ``label``."""
        if label not in self.labels:
            raise KeyError(f"no configuration {label!r}; have {', '.join(self.labels)}")
        return self.labels.index(label)

    def table(self, digits: int = 4) -> tuple[tuple[str, ...], ...]:
        """Rows ``("criterion", *labels)`` then one per criterion, values with ``digits``
        decimals (as Tables 4.1-4.4: criteria down, configurations across)."""
        rows = [("criterion", *self.labels)]
        for name, values in self.criteria.items():
            rows.append((name, *(f"{v:.{digits}f}" for v in values)))
        return tuple(rows)

    def markdown(self, digits: int = 4) -> str:
        """:meth:`table` as a Markdown table; each row's maximum in bold, minimum in italics."""
        header, *body = self.table(digits)
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for row, values in zip(body, self.criteria.values(), strict=True):
            cells = list(row[1:])
            if values.size > 1 and np.ptp(values) > 0:
                cells[int(np.argmax(values))] = f"**{cells[int(np.argmax(values))]}**"
                cells[int(np.argmin(values))] = f"_{cells[int(np.argmin(values))]}_"
            lines.append("| " + " | ".join([row[0], *cells]) + " |")
        return "\n".join(lines)


#: Most predictor steps of one call, both branches together (``(before + after) *
#: ceil(spacing / substep)``; the defaults need 75, at about 0.5 ms each): a bound on the work
#: a call can ask for (about 10 s).
MAX_PREDICTOR_STEPS = 20_000
#: Most Newton iterations per predictor step.
MAX_NEWTON = 1000


def null_space_configurations(
    model: UpperBodyModel,
    q_natural: Any,
    context: CriterionContext | None = None,
    *,
    direction: Direction | Any = "swivel",
    before: int = 2,
    after: int = 3,
    spacing: float = 0.15,
    substep: float = 0.01,
    criteria: Iterable[str | Criterion] = tuple(CRITERIA),
    respect_limits: bool = True,
    tol: float = 1e-12,
    max_newton: int = 30,
) -> NullSpaceConfigurations:
    """Move the arm through the null space to either side of ``q_natural``; tabulate criteria.

    Args:
        model: The subject's model.
        q_natural: The natural posture N [rad], (10,).
        context: Direction of motion, payload, weights for the criteria (LVR, AVR, LMA, AMA
            need a direction; LM, AM, GL ignore it). None: no direction, no payload.
        direction: ``"swivel"``, ``"null"`` or a joint-space vector (10,) (module docstring).
        before: Configurations on the A, B side (default 2).
        after: Configurations on the C, D, E side (default 3).
        spacing: Joint-space path length between neighbouring configurations [rad] > 0.
        substep: Longest predictor step [rad] > 0; the call may take at most
            :data:`MAX_PREDICTOR_STEPS` steps.
        criteria: Criteria to tabulate (names or objects); default all seven.
        respect_limits: End a branch where it would leave the joint limits.
        tol: Newton tolerance on the hand's position [m] and rotation [rad].
        max_newton: Newton iterations allowed per step (1 to :data:`MAX_NEWTON`); a step that
            does not converge ends its branch (with a message).

    Raises:
        InvalidConfigurationError: Bad ``q_natural``, counts, step sizes or direction, or a
            null-space direction that is undefined at N (e.g. the swivel with a straight elbow).
        CriterionError: Unknown criterion, or one that needs a direction the context lacks.
    """
    arr, _ = as_configuration(q_natural, "q_natural")
    q_n = arr[0].copy()
    chosen = [get_criterion(c) for c in criteria]
    for criterion in chosen:  # fail before integrating if the context is not enough
        criterion.value(model, q_n, context)
    for count, field in ((before, "before"), (after, "after")):
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
            raise InvalidConfigurationError(f"{field}: expected a count >= 0, got {count!r}")
    for value, field in ((spacing, "spacing"), (substep, "substep"), (tol, "tol")):
        if not float(value) > 0.0:
            raise InvalidConfigurationError(f"{field}: expected a value > 0, got {value!r}")
    if isinstance(max_newton, bool) or not isinstance(max_newton, int | np.integer):
        raise InvalidConfigurationError(f"max_newton: expected an integer, got {max_newton!r}")
    if not 1 <= max_newton <= MAX_NEWTON:
        raise InvalidConfigurationError(
            f"max_newton: expected an integer in [1, {MAX_NEWTON}], got {max_newton}"
        )
    steps = (int(before) + int(after)) * math.ceil(float(spacing) / float(substep))
    if steps > MAX_PREDICTOR_STEPS:
        raise InvalidConfigurationError(
            f"substep = {float(substep):g} rad with spacing = {float(spacing):g} rad and "
            f"{int(before) + int(after)} configurations needs {steps} predictor steps; at most "
            f"{MAX_PREDICTOR_STEPS} are allowed (a bound on the work): use substep >= "
            f"{(int(before) + int(after)) * float(spacing) / MAX_PREDICTOR_STEPS:.3g} rad"
        )
    kinematics = model.single_kinematics()
    target, _ = kinematics(q_n)
    start = initial_direction(kinematics, q_n, direction)
    walker = Walker(model, kinematics, target, direction, respect_limits, tol, max_newton)
    labels_before, labels_after = _labels(int(before), int(after))
    rows: list[tuple[str, Array, float, bool]] = []
    messages: list[str] = []
    for sign, labels in ((-1.0, labels_before[::-1]), (1.0, labels_after)):
        branch, message = walker.branch(q_n, sign * start, len(labels), float(spacing), substep)
        rows += [
            (label, q, sign * s, stop) for label, (q, s, stop) in zip(labels, branch, strict=False)
        ]
        if message:
            messages.append(f"{'A, B' if sign < 0 else 'C, D, E'} side: {message}")
    rows.append(("N", q_n, 0.0, False))
    rows.sort(key=lambda row: row[2])
    q = np.array([row[1] for row in rows])
    hands = model.hand_pose(q)
    error = pose_error(hands, np.broadcast_to(target, hands.shape))
    values = {c.name: np.atleast_1d(np.asarray(c.value(model, q, context), float)) for c in chosen}
    return NullSpaceConfigurations(
        labels=tuple(row[0] for row in rows),
        q=q,
        distance=np.array([row[2] for row in rows]),
        criteria=MappingProxyType(values),
        position_drift=error.position_error,
        angle_drift=error.angle_error,
        stopped_at_limit=np.array([row[3] for row in rows], dtype=bool),
        elbow=model.landmarks(q)["elbow"],
        context=context if context is not None else CriterionContext(),
        messages=tuple(messages),
    )


def _labels(before: int, after: int) -> tuple[list[str], list[str]]:
    """Labels of the two sides in path order: (A, B), (C, D, E) for (2, 3)."""
    letters = [c for c in string.ascii_uppercase if c != "N"]
    if before + after > len(letters):
        names = [f"Q{i + 1}" for i in range(before + after)]
    else:
        names = letters[: before + after]
    return names[:before], names[before:]


__all__ = ["Direction", "NullSpaceConfigurations", "null_space_configurations"]
