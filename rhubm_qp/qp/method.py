"""Deprecated: ``rhubm_qp.qp.method.QPMethod`` (the former signature; see :mod:`rhubm_qp.qp`)."""

from __future__ import annotations

from typing import Any

__all__ = ["SOFT_HAND_SCALE", "QPMethod"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from rhubm_qp import qp

        return getattr(qp, name)  # warns
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
