"""Anatomical frames from landmark positions (vectorised over frames), ISB axes for the right
side: x forward, y up/proximal, z to the right.

Each builder takes points of shape (3,) or (N, 3) and returns rotation matrices (3, 3) or
(N, 3, 3) whose columns are the frame's x, y, z axes in the coordinates of the inputs. A left
arm is either mirrored into a right arm first (what :mod:`rhubm_qp.datasets.ue_adl` does) or
built with ``side_sign = -1``, which flips the lateral direction so that z still points to the
participant's right (ISB).

=========  ===============================================================================
segment    definition (after Wu et al. 2005, with the landmarks this project has)
=========  ===============================================================================
humerus    y: elbow centre -> GH centre; x: normal of the plane (GH, EL, EM) pointing
           forward (``y x (EL - EM)``); z = x x y (ISB humerus, first option)
forearm    y: wrist centre -> elbow centre; x: normal of the plane (E, RS, US) pointing
           forward (palmar in the anatomical posture; ``y x (RS - US)``); z = x x y
hand       y: a distal metacarpal point -> wrist centre; x: ``y x (lateral - medial)``
           for a lateral/medial pair (the styloids in the static trial for UE ADL, the
           second and fifth metacarpal markers for the box-lifting set); z = x x y
thorax     y: the given up direction; z: left -> right acromion made perpendicular to y;
           x = y x z (see :mod:`rhubm_qp.datasets.mocap.calibration` for how "up" is found)
pelvis     z: left -> right ASIS; x: from the PSIS midpoint to the ASIS midpoint made
           perpendicular to z; y = z x x (ISB pelvis)
=========  ===============================================================================
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _unit(v: Array) -> Array:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / n


def frame_from_y_and_lateral(y_dir: Array, lateral: Array) -> Array:
    """Rotation with y along ``y_dir``, x = y x lateral (normalised), z = x x y."""
    y = _unit(np.asarray(y_dir, dtype=float))
    x = _unit(np.cross(y, np.asarray(lateral, dtype=float)))
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def frame_from_y_and_z(y_dir: Array, z_dir: Array) -> Array:
    """Rotation with y along ``y_dir``, z along ``z_dir`` made perpendicular to y, x = y x z."""
    y = _unit(np.asarray(y_dir, dtype=float))
    z = np.asarray(z_dir, dtype=float)
    z = _unit(z - np.sum(z * y, axis=-1, keepdims=True) * y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def humerus_frame(gh: Array, lat_epi: Array, med_epi: Array, side_sign: float = 1.0) -> Array:
    """ISB humerus frame from the GH centre and the two epicondyles."""
    elbow = 0.5 * (np.asarray(lat_epi, float) + np.asarray(med_epi, float))
    lateral = side_sign * (np.asarray(lat_epi, float) - np.asarray(med_epi, float))
    return frame_from_y_and_lateral(np.asarray(gh, float) - elbow, lateral)


def forearm_frame(elbow: Array, rad_styl: Array, uln_styl: Array, side_sign: float = 1.0) -> Array:
    """Forearm (radius) frame from the elbow centre and the two styloids."""
    wrist = 0.5 * (np.asarray(rad_styl, float) + np.asarray(uln_styl, float))
    lateral = side_sign * (np.asarray(rad_styl, float) - np.asarray(uln_styl, float))
    return frame_from_y_and_lateral(np.asarray(elbow, float) - wrist, lateral)


def hand_frame(
    wrist: Array, metacarpal: Array, rad_styl: Array, uln_styl: Array, side_sign: float = 1.0
) -> Array:
    """Hand frame from the wrist centre, a distal metacarpal point and the styloids."""
    lateral = side_sign * (np.asarray(rad_styl, float) - np.asarray(uln_styl, float))
    return frame_from_y_and_lateral(
        np.asarray(wrist, float) - np.asarray(metacarpal, float), lateral
    )


def thorax_frame(up: Array, left_acromion: Array, right_acromion: Array) -> Array:
    """Thorax frame: y = ``up``, z from the left to the right acromion (made perpendicular)."""
    return frame_from_y_and_z(
        up, np.asarray(right_acromion, float) - np.asarray(left_acromion, float)
    )


def pelvis_frame(asis_l: Array, asis_r: Array, psis_l: Array, psis_r: Array) -> Array:
    """ISB pelvis frame from the four iliac spines."""
    z = _unit(np.asarray(asis_r, float) - np.asarray(asis_l, float))
    fwd = 0.5 * (np.asarray(asis_l, float) + np.asarray(asis_r, float)) - 0.5 * (
        np.asarray(psis_l, float) + np.asarray(psis_r, float)
    )
    x = _unit(fwd - np.sum(fwd * z, axis=-1, keepdims=True) * z)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def isb_thorax_frame(ij: Array, px: Array, c7: Array, t8: Array) -> Array:
    """ISB thorax frame (Wu et al. 2005) from IJ, PX, C7 and T8 (or the nearest markers).

    y: midpoint(PX, T8) -> midpoint(IJ, C7); z: normal of the plane (IJ, C7, mid(PX, T8))
    pointing right; x = y x z (forward).
    """
    ij, px, c7, t8 = (np.asarray(p, dtype=float) for p in (ij, px, c7, t8))
    upper = 0.5 * (ij + c7)
    lower = 0.5 * (px + t8)
    y = _unit(upper - lower)
    z = _unit(np.cross(ij - lower, c7 - lower))  # points right for IJ in front of C7
    z = _unit(z - np.sum(z * y, axis=-1, keepdims=True) * y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)
