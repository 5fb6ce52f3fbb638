"""Deprecated: the step protocol lives in :mod:`rhubm_qp.ik` (module ``rhubm_qp.ik.state``)."""

from __future__ import annotations

from typing import Any

_NAMES = ("Status", "StepMethod", "StepResult", "StepState", "jacobian_at")
__all__ = list(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        from rhubm_qp._deprecation import moved
        from rhubm_qp.ik import state

        return moved(__name__, name, getattr(state, name), f"rhubm_qp.ik.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
