"""Deprecated: the method registry lives in :mod:`rhubm_qp.ik` (``rhubm_qp.ik.get_method``,
``rhubm_qp.ik.register_method``, ``rhubm_qp.ik.METHOD_NAMES``)."""

from __future__ import annotations

from typing import Any

_NAMES = ("METHOD_NAMES", "get_method")
__all__ = list(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        from rhubm_qp import ik
        from rhubm_qp._deprecation import moved

        return moved(__name__, name, getattr(ik, name), f"rhubm_qp.ik.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
