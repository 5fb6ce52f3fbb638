"""What a criterion needs besides the posture: direction of motion, joint weights, payload.

The payload masses are the dissertation's Table 3.3 (objects of the activities of daily living).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.exceptions import CriterionError

Array = NDArray[np.float64]
Part = Literal["linear", "angular"]

#: Object masses [kg] of Table 3.3, by object name.
PAYLOADS: Mapping[str, float] = MappingProxyType(
    {
        "hairbrush": 0.02,
        "cup": 0.02,
        "full_jug": 3.79,  # full 1-gallon water jug
        "empty_jug": 0.90,  # empty 1-gallon water jug
        "box": 0.52,  # cardboard box
        "duster": 0.18,  # cleaning duster
        "half_jug": 2.55,  # half-gallon water jug (pouring task)
    }
)

#: Directions shorter than this are "no motion" (the zero-direction case).
ZERO_DIRECTION = 1e-12


@dataclass(frozen=True, eq=False)
class CriterionContext:
    """Inputs of a criterion other than the joint angles.

    Attributes:
        direction: Direction of the hand's motion in the base frame, (3,) or (N, 3) (one row per
            posture of a batch), or None. Linear for LVR/LMA, angular for AVR/AMA; a (6,) or
            (N, 6) twist ``[linear; angular]`` is also accepted and each criterion takes its
            half. Only the direction matters (it is normalised); a vector shorter than
            ``ZERO_DIRECTION`` means "no motion" (see the velocity-ratio and
            mechanical-advantage modules for what that gives).
        weights: Joint weights (10,) > 0: W of the velocity ratio and W_tau of the mechanical
            advantage [kg]; None means the model's link weights (section 6.1.2.1).
        payload: Mass held at the palm centre [kg] >= 0 (gravity load only).
    """

    direction: Array | None = None
    weights: Array | None = None
    payload: float = 0.0

    def __post_init__(self) -> None:
        if self.direction is not None:
            direction = _as_float(self.direction, "direction")
            if direction.ndim not in (1, 2) or direction.shape[-1] not in (3, 6):
                raise CriterionError(
                    f"direction: expected shape (3,), (N, 3), (6,) or (N, 6), got {direction.shape}"
                )
            if not np.all(np.isfinite(direction)):
                raise CriterionError("direction: expected finite values")
            object.__setattr__(self, "direction", direction)
        if self.weights is not None:
            weights = _as_float(self.weights, "weights")
            if weights.shape != (NUM_JOINTS,) or not np.all(np.isfinite(weights) & (weights > 0)):
                raise CriterionError(
                    f"weights: expected 10 finite positive values, got {np.array2string(weights)}"
                )
            object.__setattr__(self, "weights", weights)
        try:
            payload = float(self.payload)
        except (TypeError, ValueError):
            raise CriterionError(
                f"payload: expected a mass in kg (use CriterionContext.for_payload for an object "
                f"name), got {self.payload!r}"
            ) from None
        if not math.isfinite(payload) or payload < 0.0:
            raise CriterionError(f"payload: expected a finite mass >= 0 kg, got {payload!r}")
        object.__setattr__(self, "payload", payload)

    @classmethod
    def unchecked(cls, direction: Array, payload: float) -> CriterionContext:
        """A context of a float direction (3,) or (6,) and a payload already checked by the
        caller (the tracker: one per trajectory point, from validated hand poses), without
        ``__post_init__``'s checks (about 10 us each, once per point): the same object."""
        context = object.__new__(cls)
        context.__dict__.update(direction=direction, weights=None, payload=payload)
        return context

    @classmethod
    def for_payload(cls, name: str, direction: Any = None) -> CriterionContext:
        """A context holding one of the Table 3.3 objects (see :data:`PAYLOADS`).

        Raises:
            CriterionError: ``name`` is not a Table 3.3 object; the message lists the names.
        """
        key = str(name).strip().lower()
        if key not in PAYLOADS:
            raise CriterionError(
                f"unknown payload {name!r}; expected one of: {', '.join(sorted(PAYLOADS))}"
            )
        return cls(direction=direction, payload=PAYLOADS[key])

    def replace(self, **changes: Any) -> CriterionContext:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def _as_float(value: Any, name: str) -> Array:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise CriterionError(f"{name}: expected numbers, got {type(value).__name__}") from None


def joint_weights(model: Any, context: CriterionContext | None) -> Array:
    """The context's joint weights, or the model's link weights [kg], (10,)."""
    if context is not None and context.weights is not None:
        return context.weights
    return np.asarray(model.link_weights, dtype=float)


def unit_directions(
    context: CriterionContext | None, part: Part, n: int, criterion: str
) -> tuple[Array, NDArray[np.bool_]]:
    """Unit directions (n, 3) of the context and a mask of the rows that have one.

    Rows whose direction is shorter than ``ZERO_DIRECTION`` are zero and False in the mask.

    Raises:
        CriterionError: No direction in the context, or its row count is neither 1 nor ``n``.
    """
    if context is None or context.direction is None:
        raise _no_direction(criterion, part)
    direction = context.direction
    if direction.ndim == 1:
        direction = direction[None, :]
    if direction.shape[1] == 6:
        direction = direction[:, :3] if part == "linear" else direction[:, 3:]
    rows = direction.shape[0]
    if rows != n:
        if rows != 1:
            raise _row_count(criterion, rows, n)
        direction = np.repeat(direction, n, axis=0)
    norm = np.sqrt(np.einsum("na,na->n", direction, direction))
    moving = norm > ZERO_DIRECTION
    unit = direction * (moving / np.where(moving, norm, 1.0))[:, None]
    return unit, moving


def unit_direction(
    context: CriterionContext | None, part: Part, criterion: str
) -> tuple[Array, bool]:
    """:func:`unit_directions` for one posture: the unit direction (3,) and whether it has one.

    Raises:
        CriterionError: As :func:`unit_directions` with ``n = 1``.
    """
    row, offset = direction_row(context, part, criterion)
    direction = row[offset : offset + 3] if row.shape[0] == 6 else row
    x, y, z = direction.tolist()
    norm = math.sqrt(x * x + y * y + z * z)
    if not norm > ZERO_DIRECTION:
        return np.zeros(3), False
    return direction * (1.0 / norm), True


def direction_row(
    context: CriterionContext | None, part: Part, criterion: str
) -> tuple[Array, int]:
    """The context's direction of one posture as a (3,) or (6,) row and the index of the
    part's first component in it (3 for the angular half of a 6-vector, else 0): what
    :func:`unit_direction` normalises, for the compiled gradients, which normalise it
    themselves (:func:`rhubm_qp.criteria._kinematics.unit_into`).

    Raises:
        CriterionError: As :func:`unit_direction`.
    """
    if context is None or context.direction is None:
        raise _no_direction(criterion, part)
    direction = context.direction
    if direction.ndim == 2:
        if direction.shape[0] != 1:
            raise _row_count(criterion, direction.shape[0], 1)
        direction = direction[0]
    return direction, 3 if part == "angular" and direction.shape[0] == 6 else 0


def _no_direction(criterion: str, part: Part) -> CriterionError:
    return CriterionError(
        f"{criterion} needs the direction of the hand's {part} motion: pass "
        "context=CriterionContext(direction=...)"
    )


def _row_count(criterion: str, rows: int, n: int) -> CriterionError:
    return CriterionError(
        f"{criterion}: direction has {rows} rows for {n} posture(s); expected 1 or one per posture"
    )
