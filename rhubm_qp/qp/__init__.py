"""Deprecated: the QP step lives in :mod:`rhubm_qp.ik` (:class:`rhubm_qp.ik.QPMethod`, a QP of
any tasks and limits; :func:`rhubm_qp.ik.build_ik`, :func:`rhubm_qp.ik.solve_ik`, the solver
table; the named QP methods are the recipes ``qp``, ``qp_wln``, ``qp_cwm`` of
:mod:`rhubm_qp.ik.recipes`).

Kept for one release, with a DeprecationWarning: every name below, and
``rhubm_qp.qp.QPMethod(weights, solver, hard_limits, *, hand, A, B, k, criteria, ...)`` with its
former signature (a :class:`rhubm_qp.ik.QPMethod` built by :func:`rhubm_qp.ik.qp_method`).
"""

from __future__ import annotations

from typing import Any

_SOLVE = (
    "FEASIBILITY_TOL",
    "SOLVER_TOLERANCES",
    "SolverName",
    "available_solvers",
    "build_ik",
    "check_solver",
    "solve_ik",
)
__all__ = ["SOFT_HAND_SCALE", "QPMethod", *_SOLVE]


def __getattr__(name: str) -> Any:
    from rhubm_qp._deprecation import moved

    if name == "QPMethod":
        from rhubm_qp.qp._legacy import QPMethod

        return moved(__name__, name, QPMethod, "rhubm_qp.ik.QPMethod or rhubm_qp.ik.qp_method")
    if name == "SOFT_HAND_SCALE":
        from rhubm_qp.ik.recipes import SOFT_HAND_SCALE

        return moved(__name__, name, SOFT_HAND_SCALE, "rhubm_qp.ik.SOFT_HAND_SCALE")
    if name in _SOLVE:
        from rhubm_qp.ik import solve

        return moved(__name__, name, getattr(solve, name), f"rhubm_qp.ik.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
