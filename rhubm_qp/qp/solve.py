"""Deprecated: building and solving the QP live in :mod:`rhubm_qp.ik` (``rhubm_qp.ik.solve``)."""

from __future__ import annotations

from typing import Any

_NAMES = (
    "FEASIBILITY_TOL",
    "SOLVER_TOLERANCES",
    "SolverName",
    "available_solvers",
    "build_ik",
    "check_solver",
    "solve_ik",
)
__all__ = list(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        from rhubm_qp import qp

        return getattr(qp, name)  # warns
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
