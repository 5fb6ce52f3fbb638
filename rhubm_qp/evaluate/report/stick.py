"""Stick figures of the model: the points to draw and two projections (no matplotlib here).

The figure is one polyline per posture, in the base frame (x forward, y up, z right):
left shoulder - torso top - pelvis (lumbar base) - torso top - shoulder - elbow - wrist - palm
centre - thumb tick. The torso top sits above the base at shoulder height; the left shoulder
mirrors the right one through it, so torso rotation and bending show as a tilting shoulder
line. The thumb tick points from the palm centre to the thumb side (hand z), half a hand length
long, so pronation and wrist motion show as the tick turning.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Point names along the drawn polyline.
POLYLINE = (
    "left_shoulder",
    "torso_top",
    "pelvis",
    "torso_top",
    "shoulder",
    "elbow",
    "wrist",
    "hand",
    "thumb",
)
View = Literal["front", "side", "top"]
#: Screen (horizontal, vertical) per view as base-frame axes and signs. ``front``: facing the
#: person (their right on the viewer's left); ``side``: from their right, forward to the right;
#: ``top``: from above, forward up, their right to the right.
VIEWS: dict[str, tuple[tuple[int, float], tuple[int, float]]] = {
    "front": ((2, -1.0), (1, 1.0)),
    "side": ((0, 1.0), (1, 1.0)),
    "top": ((2, 1.0), (0, 1.0)),
}


def stick_points(model: Any, q: Any) -> Array:
    """The polyline's points [m] in the base frame, (N, 9, 3); NaN for rows of ``q`` with a
    NaN (frames a method did not track)."""
    arr = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.full((arr.shape[0], len(POLYLINE), 3), np.nan)
    ok = np.all(np.isfinite(arr), axis=1)
    if not ok.any():
        return out
    qo = arr[ok]
    marks = model.landmarks(qo)
    torso = model.segment_rotations(qo)["torso"]
    hand = model.hand_pose(qo)
    zero = model.landmarks(np.zeros(arr.shape[1]))
    top0 = np.array([0.0, zero["shoulder"][1], 0.0])
    top = torso @ top0  # the torso turns about the lumbar base, the base frame's origin
    hand_length = float(np.linalg.norm(zero["hand"] - zero["wrist"]))
    points = {
        "pelvis": np.zeros_like(top),
        "torso_top": top,
        "left_shoulder": 2.0 * top - marks["shoulder"],
        "shoulder": marks["shoulder"],
        "elbow": marks["elbow"],
        "wrist": marks["wrist"],
        "hand": marks["hand"],
        "thumb": marks["hand"] + 0.5 * hand_length * hand[:, :3, 2],
    }
    out[ok] = np.stack([points[name] for name in POLYLINE], axis=1)
    return out


def project(points: Array, view: str) -> tuple[Array, Array]:
    """Screen coordinates (horizontal, vertical) [m] of points (..., 3) in ``view``."""
    (h, sh), (v, sv) = VIEWS[view]
    return sh * points[..., h], sv * points[..., v]
