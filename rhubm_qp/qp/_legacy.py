"""The former ``rhubm_qp.qp.QPMethod(weights, solver, hard_limits, ...)`` (deprecated)."""

from __future__ import annotations

from typing import Any

from rhubm_qp.ik.qp import QPMethod as _QPMethod
from rhubm_qp.ik.recipes import qp_method


class QPMethod(_QPMethod):
    """``QPMethod(weights="identity", solver="daqp", hard_limits=True, *, hand="hard", A=1,
    B=1, k=1, criteria=(), project_criteria=True, joint_limit_potential=0, max_joint_velocity
    =None, dt=1, floors=(), damping=0, fallback=True, soft_hand_weight=100)``: the method
    :func:`rhubm_qp.ik.qp_method` builds with these options (a :class:`rhubm_qp.ik.QPMethod`).
    """

    def __init__(
        self,
        weights: Any = "identity",
        solver: str | None = "daqp",
        hard_limits: bool = True,
        **options: Any,
    ) -> None:
        built = qp_method(weights=weights, solver=solver, hard_limits=hard_limits, **options)
        self.__dict__.update(built.__dict__)
        self.weights = weights
        self.hand = options.get("hand", "hard")
        self.A = float(options.get("A", 1.0))
        self.B = float(options.get("B", 1.0))
        self.k = float(options.get("k", 1.0))
