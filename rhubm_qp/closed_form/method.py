"""Deprecated: the closed-form step methods live in :mod:`rhubm_qp.ik` (``rhubm_qp.ik.LN``,
``rhubm_qp.ik.WLN``, ``rhubm_qp.ik.WLNCWM``; module ``rhubm_qp.ik.closed_form``)."""

from __future__ import annotations

from typing import Any

_NAMES = ("LN", "WLN", "WLNCWM")
__all__ = list(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        from rhubm_qp._deprecation import moved
        from rhubm_qp.ik import closed_form

        return moved(__name__, name, getattr(closed_form, name), f"rhubm_qp.ik.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
