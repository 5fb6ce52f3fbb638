"""The IK gains that go with a posture prior: what ``qp_human`` and ``wln_human`` read.

Stored in the prior file's ``ik`` section (:meth:`~rhubm_qp.prior.PosturePrior.with_ik`) by
``rhubm-qp fit``; a file without them gets :data:`DEFAULT_GAINS`.

=====================  ======================================================================
key                    meaning
=====================  ======================================================================
``form``               ``"blend-per-frame/1"``: ``q_t = q_start + alpha wrap(q* - q_start)``,
                       formed once per trajectory point (:class:`~rhubm_qp.tasks.PosturePriorTask`)
``alpha``              the blend per point, in (0, 1]
``weights``            per-joint weights ``w`` (10,) of the posture cost [1/rad^2], relative
                       to the shoulder joints' (1)
``elbow_cost``         ``c_E`` of the elbow-position cost [1/m^2] in the same units
``velocity_limits_deg_s``  the joint speed limits (10,) [deg/s] (:mod:`rhubm_qp.body.joint_speeds`)
``start_offset``       ``k`` in [0, 1]: the share of the start posture's residual carried along
                       the trajectory, ``q* + k wrap(q_0 - q*_0)`` and the elbow's likewise
                       (:class:`~rhubm_qp.tasks.FramePrior`); a file that has gains but no
                       ``start_offset`` (written before it existed) reads as 0, what its gains
                       were fitted with
=====================  ======================================================================

Defaults (the issue-11 research, nested leave-one-participant-out on the shipped right arms):
the median of the eight folds' inner-CV picks, rounded: alpha 0.1, weights torso 60 (x3),
shoulder 1 (x3), elbow 4, pronation 0.01 (the prior's least reliable joint), wrist 5 (x2),
elbow cost 40. Fitting all six per fold was no better than these fixed values (4.37 vs 4.28 deg
mean arm RMS), so ``rhubm-qp fit`` refits at most alpha and the torso weight, and the start
offset (default 1: the person's residual at the start posture kept whole). The offset is issue
28's research's largest gain: ``qp_human`` on leave-one-participant-out of the shipped data,
4.97 / 5.14 / 5.46 / 4.27 -> 3.82 / 4.00 / 4.15 / 3.76 deg mean arm RMS per task, each fold
fitting its own (0.75-1.0; ``docs/prior.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rhubm_qp.body.joint_speeds import HUMAN_SPEED_LIMITS_DEG_S
from rhubm_qp.exceptions import PriorError

IK_FORM = "blend-per-frame/1"

#: Joint groups of the posture weights (0-based): torso, shoulder, elbow, forearm, wrist.
WEIGHT_GROUPS: dict[str, tuple[int, ...]] = {
    "torso": (0, 1, 2),
    "shoulder": (3, 4, 5),
    "elbow": (6,),
    "forearm": (7,),
    "wrist": (8, 9),
}


@dataclass(frozen=True)
class IKGains:
    """The gains of the prior in the IK (module docstring).

    Attributes:
        alpha: Blend per point in (0, 1].
        weights: Posture weights (10,) >= 0 [1/rad^2].
        elbow_cost: Elbow cost >= 0 [1/m^2] (0: no elbow term).
        velocity_limits_deg_s: Joint speed limits (10,) > 0 [deg/s].
        start_offset: Share in [0, 1] of the start posture's residual from the prior carried
            along the trajectory (module docstring).
    """

    alpha: float = 0.1
    weights: tuple[float, ...] = (60.0, 60.0, 60.0, 1.0, 1.0, 1.0, 4.0, 0.01, 5.0, 5.0)
    elbow_cost: float = 40.0
    velocity_limits_deg_s: tuple[float, ...] = HUMAN_SPEED_LIMITS_DEG_S
    start_offset: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.alpha) and 0.0 < self.alpha <= 1.0):
            raise PriorError(f"IK gains: alpha must be in (0, 1], got {self.alpha!r}")
        w = np.asarray(self.weights, dtype=float)
        if w.shape != (10,) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise PriorError(f"IK gains: weights must be 10 finite values >= 0, got {self.weights}")
        if not (math.isfinite(self.elbow_cost) and self.elbow_cost >= 0.0):
            raise PriorError(f"IK gains: elbow_cost must be >= 0, got {self.elbow_cost!r}")
        v = np.asarray(self.velocity_limits_deg_s, dtype=float)
        if v.shape != (10,) or np.any(~(v > 0)):
            raise PriorError(
                f"IK gains: velocity_limits_deg_s must be 10 values > 0, got "
                f"{self.velocity_limits_deg_s}"
            )
        k = self.start_offset
        if isinstance(k, bool) or not (isinstance(k, int | float) and 0.0 <= k <= 1.0):
            raise PriorError(f"IK gains: start_offset must be in [0, 1], got {k!r}")
        object.__setattr__(self, "start_offset", float(k))
        object.__setattr__(self, "weights", tuple(float(x) for x in w))
        object.__setattr__(self, "velocity_limits_deg_s", tuple(float(x) for x in v))

    def to_dict(self) -> dict[str, Any]:
        return {
            "form": IK_FORM,
            "alpha": float(self.alpha),
            "weights": list(self.weights),
            "elbow_cost": float(self.elbow_cost),
            "velocity_limits_deg_s": list(self.velocity_limits_deg_s),
            "start_offset": float(self.start_offset),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> IKGains:
        """The gains of a prior file's ``ik`` section; missing keys take the defaults, but for
        ``start_offset``, which reads as 0 in a section that has other gains (a file written
        before it existed: what its gains were fitted with).

        Raises:
            PriorError: Another form, or values out of range.
        """
        form = data.get("form", IK_FORM)
        if form != IK_FORM:
            raise PriorError(f"IK gains of form {form!r}; this version reads {IK_FORM!r}")
        default = cls()
        fitted_before = bool(data) and "start_offset" not in data
        try:
            return cls(
                alpha=float(data.get("alpha", default.alpha)),
                weights=tuple(float(x) for x in data.get("weights", default.weights)),
                elbow_cost=float(data.get("elbow_cost", default.elbow_cost)),
                velocity_limits_deg_s=tuple(
                    float(x)
                    for x in data.get("velocity_limits_deg_s", default.velocity_limits_deg_s)
                ),
                start_offset=0.0
                if fitted_before
                else float(data.get("start_offset", default.start_offset)),
            )
        except (TypeError, ValueError) as err:
            raise PriorError(f"bad IK gains {dict(data)!r}: {err}") from None

    def with_group_weight(self, group: str, value: float) -> IKGains:
        """These gains with one weight group (:data:`WEIGHT_GROUPS`) set to ``value``."""
        w = list(self.weights)
        for j in WEIGHT_GROUPS[group]:
            w[j] = float(value)
        return IKGains(
            self.alpha, tuple(w), self.elbow_cost, self.velocity_limits_deg_s, self.start_offset
        )


#: The defaults of the module docstring.
DEFAULT_GAINS = IKGains()

__all__ = ["DEFAULT_GAINS", "IK_FORM", "WEIGHT_GROUPS", "IKGains"]
