"""Deprecated: ``rhubm_qp.qp.method.QPMethod`` (the former signature; see :mod:`rhubm_qp.qp`)."""

from __future__ import annotations

from typing import Any

_NAMES = ("SOFT_HAND_SCALE", "QPMethod")
__all__ = list(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        from rhubm_qp import qp

        return getattr(qp, name)  # warns
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
