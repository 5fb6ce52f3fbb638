"""Deprecated: :class:`TrackResult` lives in :mod:`rhubm_qp.ik` (module ``rhubm_qp.ik.result``)."""

from __future__ import annotations

from typing import Any

_NAMES = ("TrackResult", "summary", "weight_rows")
__all__ = list(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        from rhubm_qp._deprecation import moved
        from rhubm_qp.ik import result

        return moved(__name__, name, getattr(result, name), f"rhubm_qp.ik.result.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
