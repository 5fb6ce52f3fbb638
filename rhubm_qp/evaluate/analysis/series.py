"""The criteria along a measured trial, with the hand's direction of motion (chapter 5, step 1).

:func:`criterion_series` is the first step of :func:`~rhubm_qp.evaluate.analysis.phase_dominance`:
each criterion per frame of a trial, the direction of motion from finite differences of the hand
pose.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.rotations import log_so3
from rhubm_qp.body.validation import as_configuration
from rhubm_qp.criteria import CRITERIA, Criterion, CriterionContext, get_criterion
from rhubm_qp.exceptions import CriterionError

if TYPE_CHECKING:
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CriterionSeries:
    """Criteria along one trial (:func:`criterion_series`).

    Attributes:
        values: Criterion name -> value per frame, (N,).
        linear_velocity: Palm-centre velocity [m/s] (m/frame without a rate), (N, 3).
        angular_velocity: Hand angular velocity, base frame [rad/s] (rad/frame), (N, 3).
        rate: Frame rate [Hz] or None.
        payload: Mass in the hand [kg].
    """

    values: Mapping[str, Array]
    linear_velocity: Array
    angular_velocity: Array
    rate: float | None
    payload: float


def criterion_series(
    model: UpperBodyModel,
    q: Any,
    criteria: Iterable[str | Criterion] = tuple(CRITERIA),
    *,
    payload: float | str = 0.0,
    rate: float | None = None,
    weights: Any = None,
    still_speed: tuple[float, float] = (0.0, 0.0),
) -> CriterionSeries:
    """The criteria along a trajectory ``q`` (N, 10) [rad], with its direction of motion.

    The direction of each frame is the hand's velocity by finite differences: the palm centre's
    (``numpy.gradient``: central, one-sided at the ends) for LVR/LMA, and the base-frame angular
    velocity ``log(R_{i+1} R_{i-1}^T) / 2`` (one-sided at the ends) for AVR/AMA. A frame whose
    speed is at most ``still_speed`` (linear, angular) has no direction; the criteria define
    that case (LVR, AVR, LMA, AMA give 0). One frame has no motion at all.

    Args:
        payload: Mass in the hand [kg] or a Table 3.3 object name (GL).
        rate: Frame rate [Hz]: velocities per second (else per frame).
        weights: Joint weights (10,) for the velocity ratio / mechanical advantage (None: the
            model's link weights).
        still_speed: Speeds [m/s, rad/s] (per frame without ``rate``) counted as still.
    """
    arr, _ = as_configuration(q)
    if isinstance(payload, str):
        payload = CriterionContext.for_payload(payload).payload
    if rate is not None and not float(rate) > 0.0:
        raise CriterionError(f"rate: expected a frame rate > 0 Hz, got {rate!r}")
    hand = model.hand_pose(arr)
    linear: Array = np.zeros((len(arr), 3))
    angular: Array = np.zeros((len(arr), 3))
    if len(arr) > 1:
        linear = np.gradient(hand[:, :3, 3], axis=0)
        rot = hand[:, :3, :3]
        later = np.concatenate([rot[1:2], rot[2:], rot[-1:]])
        earlier = np.concatenate([rot[:1], rot[:-2], rot[-2:-1]])
        angular = log_so3(later @ np.swapaxes(earlier, 1, 2))
        angular[1:-1] /= 2.0
    scale = 1.0 if rate is None else float(rate)
    linear, angular = linear * scale, angular * scale
    for velocity, limit in zip((linear, angular), still_speed, strict=True):
        velocity[np.linalg.norm(velocity, axis=1) <= float(limit)] = 0.0
    context = CriterionContext(
        direction=np.hstack([linear, angular]), weights=weights, payload=float(payload)
    )
    values = {
        c.name: np.asarray(c.value(model, arr, context), float)
        for c in map(get_criterion, criteria)
    }
    return CriterionSeries(
        MappingProxyType(values),
        linear,
        angular,
        None if rate is None else float(rate),
        float(payload),
    )


__all__ = ["CriterionSeries", "criterion_series"]
