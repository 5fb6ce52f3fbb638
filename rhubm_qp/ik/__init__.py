"""The IK core: step methods, their registry, and tracking a hand trajectory with them.

=========================  =====================================================================
module                     contents
=========================  =====================================================================
``ik.state``               the step protocol :class:`StepMethod` (every attribute the tracker
                           reads), :class:`StepState`, :class:`StepResult`, :class:`Status`
``ik.closed_form``         the closed-form methods :class:`LN`, :class:`WLN`, :class:`WLNCWM`
                           (their math: :mod:`rhubm_qp.ik.least_norm`)
``ik.qp``                  :class:`QPMethod`: a QP of any tasks and limits, with its fallback
``ik.solve``               :func:`build_ik`, :func:`solve_ik`, :data:`SOLVER_TOLERANCES`
``ik.recipes``             the named methods as recipes: ``ln``, ``wln``, ``wln_cwm``, ``qp``,
                           ``qp_wln``, ``qp_cwm`` and :func:`qp_method`
``ik.registry``            :func:`register_method`, :func:`get_method`: names, ``module:recipe``
                           references and typed options
``ik.tracking``            :func:`track`: a hand trajectory point by point (sections 3.5, 6.1.1)
``ik.result``              :class:`TrackResult`
=========================  =====================================================================

The extension points of the terms stay :mod:`rhubm_qp.tasks` and :mod:`rhubm_qp.limits`; a
method of yours is a recipe returning ``QPMethod(tasks=[...], limits=[...], solver=...)`` (or
any :class:`StepMethod`), named by ``module.path:recipe`` or registered with
:func:`register_method`. The QP modules (mink, MuJoCo, qpsolvers) load only when a QP method
is built: ``import rhubm_qp`` stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rhubm_qp.criteria.step_state import StepState
from rhubm_qp.ik.closed_form import LN, WLN, WLNCWM
from rhubm_qp.ik.recipes import SOFT_HAND_SCALE, qp_method
from rhubm_qp.ik.registry import (
    METHOD_NAMES,
    get_method,
    method_names,
    parse_method_text,
    register_method,
    resolve_recipe,
)
from rhubm_qp.ik.result import TrackResult
from rhubm_qp.ik.state import Status, StepMethod, StepResult
from rhubm_qp.ik.tracking import MAX_STEP_ANGLE_RAD, MAX_STEP_POSITION_M, track

if TYPE_CHECKING:  # the lazy names below, for the type checker
    from rhubm_qp.ik.qp import QPMethod
    from rhubm_qp.ik.solve import (
        FEASIBILITY_TOL,
        RELAXED_WEIGHT,
        SOLVER_TOLERANCES,
        SolverName,
        available_solvers,
        build_ik,
        check_solver,
        solve_ik,
    )

#: Names loaded on first use, with the module that holds them (the QP modules import mink).
_LAZY = {
    "QPMethod": "rhubm_qp.ik.qp",
    "build_ik": "rhubm_qp.ik.solve",
    "solve_ik": "rhubm_qp.ik.solve",
    "check_solver": "rhubm_qp.ik.solve",
    "available_solvers": "rhubm_qp.ik.solve",
    "SOLVER_TOLERANCES": "rhubm_qp.ik.solve",
    "FEASIBILITY_TOL": "rhubm_qp.ik.solve",
    "RELAXED_WEIGHT": "rhubm_qp.ik.solve",
    "SolverName": "rhubm_qp.ik.solve",
}

__all__ = [
    "FEASIBILITY_TOL",
    "LN",
    "MAX_STEP_ANGLE_RAD",
    "MAX_STEP_POSITION_M",
    "METHOD_NAMES",
    "RELAXED_WEIGHT",
    "SOFT_HAND_SCALE",
    "SOLVER_TOLERANCES",
    "WLN",
    "WLNCWM",
    "QPMethod",
    "SolverName",
    "Status",
    "StepMethod",
    "StepResult",
    "StepState",
    "TrackResult",
    "available_solvers",
    "build_ik",
    "check_solver",
    "get_method",
    "method_names",
    "parse_method_text",
    "qp_method",
    "register_method",
    "resolve_recipe",
    "solve_ik",
    "track",
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
