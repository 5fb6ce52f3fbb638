"""Prediction: a person's arm motion from a hand path, with no measurement of the arm.

``rhubm_qp.predict(hand, height=..., mass=...)`` (:func:`~rhubm_qp.prediction.run.predict`)
and ``rhubm-qp predict HAND --out OUT`` (:mod:`rhubm_qp.cli.predict`). The hand path
(:mod:`~rhubm_qp.prediction.hand_input`), a minimum-jerk path through waypoints
(:mod:`~rhubm_qp.prediction.waypoints`), the reach check (:mod:`~rhubm_qp.prediction.reach`)
and the output folder (:mod:`~rhubm_qp.prediction.outputs`).
"""

from __future__ import annotations

from rhubm_qp.prediction.hand_input import HandPath, hand_path, read_hand_csv, write_hand_csv
from rhubm_qp.prediction.reach import ReachCheck, check_reach
from rhubm_qp.prediction.run import Prediction, person, predict
from rhubm_qp.prediction.waypoints import minimum_jerk, waypoint_path

__all__ = [
    "HandPath",
    "Prediction",
    "ReachCheck",
    "check_reach",
    "hand_path",
    "minimum_jerk",
    "person",
    "predict",
    "read_hand_csv",
    "waypoint_path",
    "write_hand_csv",
]
