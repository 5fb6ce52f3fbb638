"""rhubm-qp: human-like arm motion from hand trajectories.

A subject-specific 10-joint upper-body model (the dissertation's RHUBM), its performance
criteria, least-norm and weighted-least-norm inverse kinematics, and the same weights as terms
of a quadratic program solved with mink.

``rhubm_qp.track(model, hand, q0, method=...)`` tracks a hand trajectory with any method
(``ln``, ``wln``, ``wln_cwm``, ``qp``, ``qp_wln``, ``qp_cwm``, a ``"module.path:recipe"`` of
yours, or a method object): :mod:`rhubm_qp.ik`, the IK core. ``rhubm_qp.predict(hand,
height=..., mass=...)`` predicts a person's arm motion from a hand path alone
(:mod:`rhubm_qp.prediction`).
"""

from __future__ import annotations

from rhubm_qp._plumbing.version import __version__
from rhubm_qp.body.joint_ranges import JointRanges, default_ranges
from rhubm_qp.body.joints import JOINT_NAMES
from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.body.subject import Subject, link_weights
from rhubm_qp.exceptions import RhubmError
from rhubm_qp.ik import TrackResult, track

__all__ = [
    "JOINT_NAMES",
    "JointRanges",
    "RhubmError",
    "Subject",
    "TrackResult",
    "UpperBodyModel",
    "__version__",
    "default_ranges",
    "link_weights",
    "predict",
    "track",
]


def __getattr__(name: str) -> object:
    """``rhubm_qp.predict`` imported when first used (its modules read the prior, the IK and
    the report's writers: ``import rhubm_qp`` stays light)."""
    if name == "predict":
        from rhubm_qp.prediction import predict

        return predict
    raise AttributeError(f"module 'rhubm_qp' has no attribute {name!r}")
