"""``rhubm_qp.track``: the tracking module's former home (deprecated; now :mod:`rhubm_qp.ik`).

``rhubm_qp.track(model, hand, q0, method=...)`` is the function :func:`rhubm_qp.ik.track` and
stays so. ``from rhubm_qp.track import TrackResult, track, MAX_STEP_POSITION_M, ...`` keeps
working for one release, with a DeprecationWarning: import them from :mod:`rhubm_qp.ik`.
"""

from __future__ import annotations

from typing import Any

_NAMES = ("MAX_STEP_ANGLE_RAD", "MAX_STEP_POSITION_M", "TrackResult", "track")
__all__ = list(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        from rhubm_qp import ik
        from rhubm_qp._deprecation import moved

        return moved(__name__, name, getattr(ik, name), f"rhubm_qp.ik.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
