"""Human joint speeds: the velocity limits of ``qp_human``, and how they come from data.

The default limits :data:`HUMAN_SPEED_LIMITS_DEG_S` are those :func:`speed_limits` gives on
the shipped UE ADL trials (8 participants, both arms, trials 1-2 of the 4 tasks, 69,180
reliable frames; ``rhubm-qp fit`` recomputes them from its training data and stores them in the
prior file):

1. per trial, the speed of every joint by central differences of the measured angles over the
   trial's time (:func:`joint_speeds`; the data are low-passed at 10 Hz), on the frames the
   marker pipeline did not flag;
2. per joint, the largest speed over every trial of every person and arm;
3. the limit is ``factor`` (1.5) times that peak, rounded to ``round_to`` (10 deg/s): about
   1.5-2 times each person's 99.9th percentile, so a person's own fastest frame is inside it;
4. the torso joints get a floor of ``floor`` (60 deg/s): the participants were asked to keep
   the trunk still and the torso is fitted with a weak prior, so its measured speeds (at most
   31 deg/s) describe the instruction, not people.

==============================  ==============  ==============  =========
joint                           R max [deg/s]   L max [deg/s]   limit
==============================  ==============  ==============  =========
torso_lateral_flexion                 8              10             60
torso_flexion                        17              21             60
torso_rotation                       28              31             60
shoulder_horizontal_flexion         315             237            470
shoulder_abduction                  245             223            370
shoulder_rotation                   244             237            370
elbow_flexion                       243             261            390
forearm_pronation                   513             426            770
wrist_flexion                       306             314            470
wrist_deviation                     167             362            540
==============================  ==============  ==============  =========
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import JOINT_NAMES, NUM_JOINTS
from rhubm_qp.exceptions import RhubmError

Array = NDArray[np.float64]

#: Default joint speed limits [deg/s], :data:`rhubm_qp.body.joints.JOINT_NAMES` order (module
#: docstring; ``speed_limits`` of the shipped trials).
HUMAN_SPEED_LIMITS_DEG_S: tuple[float, ...] = (
    60.0,
    60.0,
    60.0,
    470.0,
    370.0,
    370.0,
    390.0,
    770.0,
    470.0,
    540.0,
)
#: The rule's parameters: the factor on the peak, the rounding [deg/s], the torso floor [deg/s].
SPEED_FACTOR = 1.5
SPEED_ROUNDING_DEG_S = 10.0
TORSO_FLOOR_DEG_S = 60.0
#: The torso joints (0-based) that get the floor.
TORSO_JOINTS: tuple[int, ...] = (0, 1, 2)


def joint_speeds(q: Any, time: Any, valid: Any = None) -> Array:
    """Absolute joint speeds [rad/s] (M, 10) of one trial: central differences of ``q`` (N, 10)
    [rad] over ``time`` (N,) [s] (one-sided at the ends), on the frames where ``valid`` (N,)
    is True (default all) and the speed is finite.

    Raises:
        RhubmError: Shapes that do not match, fewer than 2 frames, or time not increasing.
    """
    q = np.asarray(q, dtype=float)
    t = np.asarray(time, dtype=float)
    if q.ndim != 2 or q.shape[1] != NUM_JOINTS or t.shape != (q.shape[0],):
        raise RhubmError(
            f"joint_speeds: expected q (N, 10) and time (N,), got {q.shape}, {t.shape}"
        )
    if q.shape[0] < 2 or not np.all(np.diff(t) > 0.0):
        raise RhubmError("joint_speeds: need at least 2 frames at increasing times")
    speed = np.abs(np.gradient(q, t, axis=0))
    keep = np.all(np.isfinite(speed), axis=1)
    if valid is not None:
        keep &= np.asarray(valid, dtype=bool)
    return speed[keep]


def speed_limits(
    trials: Iterable[tuple[Any, Any, Any]],
    *,
    factor: float = SPEED_FACTOR,
    round_to: float = SPEED_ROUNDING_DEG_S,
    floor: float = TORSO_FLOOR_DEG_S,
) -> tuple[Array, Array]:
    """Velocity limits [deg/s] (10,) from measured trials, and the peaks they come from.

    Args:
        trials: ``(q (N, 10) [rad], time (N,) [s], valid (N,) or None)`` per trial.
        factor: The limit over the peak (1.5).
        round_to: Rounding of the limit [deg/s] (to the nearest multiple).
        floor: Least limit of the torso joints [deg/s] (module docstring).

    Returns:
        ``(limits, peaks)``, both [deg/s] (10,).

    Raises:
        RhubmError: No trial with a usable frame.
    """
    peaks = np.full(NUM_JOINTS, -np.inf)
    for q, time, valid in trials:
        speed = joint_speeds(q, time, valid)
        if speed.shape[0]:
            peaks = np.maximum(peaks, np.rad2deg(speed.max(axis=0)))
    if not np.all(np.isfinite(peaks)):
        raise RhubmError("speed_limits: no trial with a reliable frame")
    limits = np.round(factor * peaks / round_to) * round_to
    limits = np.maximum(limits, round_to)  # never a zero limit
    torso = list(TORSO_JOINTS)
    limits[torso] = np.maximum(limits[torso], floor)
    return limits, peaks


def human_speed_limits() -> Array:
    """:data:`HUMAN_SPEED_LIMITS_DEG_S` in [rad/s] (10,)."""
    return np.deg2rad(np.asarray(HUMAN_SPEED_LIMITS_DEG_S, dtype=float))


def speed_limit_table(limits_deg_s: Any) -> dict[str, float]:
    """Limits [deg/s] by joint name."""
    values = np.asarray(limits_deg_s, dtype=float).reshape(NUM_JOINTS)
    return {name: float(v) for name, v in zip(JOINT_NAMES, values, strict=True)}


__all__ = [
    "HUMAN_SPEED_LIMITS_DEG_S",
    "SPEED_FACTOR",
    "SPEED_ROUNDING_DEG_S",
    "TORSO_FLOOR_DEG_S",
    "TORSO_JOINTS",
    "human_speed_limits",
    "joint_speeds",
    "speed_limit_table",
    "speed_limits",
]
