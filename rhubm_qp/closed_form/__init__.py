"""Least-norm and weighted-least-norm IK steps (dissertation sections 6.1.1-6.1.2).

LN (eqs. 6.2-6.4)::

    dq = J^+ dx,    J^+ = J^T (J J^T)^-1

WLN (Whitney; Chan and Dubey; eqs. 6.9-6.10), with ``W = diag(w)`` [kg] and ``w > 0``::

    dq = W^-1 J^T (J W^-1 J^T)^-1 dx

which minimises ``dq^T W dq`` subject to ``J dq = dx``. ``dx`` is the 6-vector ``[m; rad]``
of :func:`rhubm_qp.rotations.pose_error`; ``J`` the geometric hand Jacobian (linear rows first).
A weight of ``inf`` freezes its joint (``W^-1 = 0``).

**Damping near singularities.** Let ``s_min`` be the smallest singular value of the weighted
Jacobian ``J W^-1/2`` (of ``J`` for LN). Below :data:`DAMPING_THRESHOLD` (eps) the inverse is
replaced by the damped least-squares one ``(J W^-1 J^T + lambda^2 I)^-1`` with the variable
damping of Nakamura and Hanafusa (1986) / Maciejewski and Klein (1988)::

    lambda^2 = (1 - (s_min / eps)^2) lambda_max^2    for s_min < eps,  0 otherwise

with ``lambda_max =`` :data:`DAMPING_MAX`. So away from singularities the step is exactly eq.
6.4 / 6.10, and at a singularity its size stays bounded (``|dq_W| <= |dx| / (2 lambda)``).
The singular values carry the Jacobian's mixed units (m/rad for the linear rows, 1 for the
angular rows, divided by sqrt(kg) when weighted). Over 20 000 uniform random postures inside
the default limits (1.75 m, 70 kg), ``s_min`` of ``J`` had its 0.1 % quantile at 0.044 and of
``J W_link^-1/2`` at 0.020: eps = 0.02 damps only the genuinely near-singular ones.

The step is solved through one symmetric eigen-decomposition of the 6 x 6 matrix
``J W^-1 J^T`` (the LAPACK routine of ``numpy.linalg.eigh``, about 4 us), which gives ``s_min``
for the switch and the (damped) inverse together; no pseudo-inverse or SVD of ``J``. Without damping
(``damping=None``), ``s_min <= SINGULAR_RCOND s_max`` raises instead of returning a huge step.

This package is the closed-form math (module ``closed_form.solve``). The step methods on it,
:class:`~rhubm_qp.ik.LN`, :class:`~rhubm_qp.ik.WLN` and :class:`~rhubm_qp.ik.WLNCWM`, live in
:mod:`rhubm_qp.ik` (``rhubm_qp.closed_form.LN`` etc. keep working for one release, with a
DeprecationWarning).
"""

from __future__ import annotations

from typing import Any

from rhubm_qp.closed_form.solve import (
    DAMPING_MAX,
    DAMPING_THRESHOLD,
    SINGULAR_RCOND,
    VARIABLE_DAMPING,
    Damping,
    DampingSpec,
    StepSolution,
    inverse_weights,
    ln_step,
    solve_step,
    solve_unchecked,
    wln_step,
)

__all__ = [
    "DAMPING_MAX",
    "DAMPING_THRESHOLD",
    "SINGULAR_RCOND",
    "VARIABLE_DAMPING",
    "Damping",
    "DampingSpec",
    "StepSolution",
    "inverse_weights",
    "ln_step",
    "solve_step",
    "solve_unchecked",
    "wln_step",
]

_MOVED = {
    "LN": "rhubm_qp.ik.closed_form",
    "WLN": "rhubm_qp.ik.closed_form",
    "WLNCWM": "rhubm_qp.ik.closed_form",
    "StepMethod": "rhubm_qp.ik.state",
    "StepResult": "rhubm_qp.ik.state",
    "StepState": "rhubm_qp.ik.state",
}


def __getattr__(name: str) -> Any:
    """The step methods and the step protocol, moved to :mod:`rhubm_qp.ik` (deprecated)."""
    if name in _MOVED:
        from rhubm_qp._deprecation import moved
        from rhubm_qp.ik import closed_form, state

        module = closed_form if _MOVED[name].endswith("closed_form") else state
        return moved(__name__, name, getattr(module, name), f"rhubm_qp.ik.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
