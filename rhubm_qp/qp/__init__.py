"""The IK step as a quadratic program (method.md section 8), with the closed forms' interface.

Each step solves, for the joint step ``dq`` [rad]::

    minimise    1/2 dq^T P dq + q^T dq          P = W + sum of the cost terms
    subject to  G dq <= h,  lb <= dq <= ub      joint limits, velocity limits, criterion floors
                A dq = b                        the hard hand task: J dq = error6

built by :func:`build_ik` from :mod:`rhubm_qp.tasks` and :mod:`rhubm_qp.limits` (an inspectable
:class:`qpsolvers.Problem`) and solved by :func:`solve_ik` with the backend named ``solver``
and its tolerances from :data:`SOLVER_TOLERANCES`. With ``W = diag(w)``, the hand task hard and
no inequality active the solution is the closed-form WLN step ``W^-1 J^T (J W^-1 J^T)^-1
error6`` (LN for ``w = 1``); where they differ is where a limit binds.

:class:`QPMethod` is the step method (``.step(model, q, error6, state) -> StepResult``) that
:func:`rhubm_qp.track` runs for ``method="qp" | "qp_wln" | "qp_cwm"`` (module ``qp.method``;
building and solving, with the solver table, are ``qp.solve``). It takes the hand Jacobian from
the tracker's state, else from MuJoCo; the combined weights and any criterion terms read it
through the single-posture fast path (:class:`~rhubm_qp.weights.CombinedWeights`), so a
``"qp_cwm"`` step costs about as much as one ``mink.solve_ik`` with prebuilt limits.

**When the QP has no solution** (the hand target cannot be met within the hard limits, or a
singular Jacobian makes ``J dq = error6`` inconsistent), :func:`solve_ik` raises
:class:`~rhubm_qp.exceptions.QPError` carrying the problem. :meth:`QPMethod.step` then solves
again with the hand task *soft* (a cost ``soft_hand_weight * mean(w)`` times the squared error
in units of 1 mm and 1 degree) under the same hard limits, and returns that step with status
``"soft_fallback"`` (the tracker flags the frame). It never returns a silent zero step: if the
fallback fails as well, it raises :class:`~rhubm_qp.exceptions.QPError`.
"""

from __future__ import annotations

from rhubm_qp.qp.method import SOFT_HAND_SCALE, QPMethod
from rhubm_qp.qp.solve import (
    FEASIBILITY_TOL,
    SOLVER_TOLERANCES,
    SolverName,
    available_solvers,
    build_ik,
    check_solver,
    solve_ik,
)

__all__ = [
    "FEASIBILITY_TOL",
    "SOFT_HAND_SCALE",
    "SOLVER_TOLERANCES",
    "QPMethod",
    "SolverName",
    "available_solvers",
    "build_ik",
    "check_solver",
    "solve_ik",
]
