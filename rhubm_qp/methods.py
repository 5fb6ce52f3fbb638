"""IK step methods by name: the closed forms and their quadratic-program twins.

=========  ==============================================  ===========================
name       method                                          class
=========  ==============================================  ===========================
ln         least norm, eq. 6.4                             ``closed_form.LN``
wln        weighted least norm, link weights, eq. 6.10     ``closed_form.WLN``
wln_cwm    WLN with combined weights, eq. 6.20             ``closed_form.WLNCWM``
qp         QP twin of LN                                   ``qp.QPMethod(weights="none")``
qp_wln     QP twin of WLN                                  ``qp.QPMethod(weights="link")``
qp_cwm     QP twin of WLN_CWM                              ``qp.QPMethod(weights="cwm")``
=========  ==============================================  ===========================

The QP module (mink, qpsolvers) is imported only when a QP method is asked for.
"""

from __future__ import annotations

from typing import Any

from rhubm_qp.closed_form import LN, WLN, WLNCWM
from rhubm_qp.exceptions import TrackingError
from rhubm_qp.steps import StepMethod

__all__ = ["METHOD_NAMES", "get_method"]

_CLOSED_FORM: dict[str, Any] = {"ln": LN, "wln": WLN, "wln_cwm": WLNCWM}
_QP_WEIGHTS = {"qp": "none", "qp_wln": "link", "qp_cwm": "cwm"}
#: Every name :func:`get_method` resolves.
METHOD_NAMES: tuple[str, ...] = (*_CLOSED_FORM, *_QP_WEIGHTS)


def get_method(name: str | StepMethod, solver: str | None = None, **options: Any) -> StepMethod:
    """The step method called ``name``, built with ``options``; a method object passes through.

    Args:
        name: One of :data:`METHOD_NAMES` (case-insensitive; ``"wln-cwm"`` works too), or an
            object with ``.name`` and ``.step``.
        solver: QP solver name (``"osqp"``, ``"proxqp"``, ``"daqp"``, ...), QP methods only.
        **options: Keyword arguments of the method's class (e.g. ``A``, ``B``, ``k``,
            ``damping``).

    Raises:
        TrackingError: Unknown name, options the method does not take, or ``solver`` given to
            a closed-form method.
    """
    if not isinstance(name, str):
        if isinstance(name, StepMethod):
            if options or solver is not None:
                raise TrackingError(
                    f"method options/solver given together with a method object {name!r}; "
                    "configure the object itself"
                )
            return name
        raise TrackingError(
            f"method: expected a name ({', '.join(METHOD_NAMES)}) or an object with .name and "
            f".step(model, q, error6, state), got {type(name).__name__}"
        )
    key = name.strip().lower().replace("-", "_")
    if key in _CLOSED_FORM:
        if solver is not None:
            raise TrackingError(f"solver={solver!r} applies to the QP methods only, not {key!r}")
        cls = _CLOSED_FORM[key]
        try:
            return cls(**options)
        except TypeError as exc:
            raise TrackingError(
                f"method {key!r}: invalid options {sorted(options)} ({exc})"
            ) from None
    if key in _QP_WEIGHTS:
        from rhubm_qp.qp import QPMethod  # lazy: pulls in mink and the QP solvers

        try:
            return QPMethod(weights=_QP_WEIGHTS[key], solver=solver, **options)
        except TypeError as exc:
            raise TrackingError(
                f"method {key!r}: invalid options {sorted(options)} ({exc})"
            ) from None
    raise TrackingError(f"unknown method {name!r}; expected one of: {', '.join(METHOD_NAMES)}")
