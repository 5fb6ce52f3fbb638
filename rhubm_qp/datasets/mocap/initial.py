"""Analytic joint angles from measured segment orientations: the fit's start.

Per frame, in the model's sequences (:mod:`rhubm_qp.body.conventions`):

* torso q1..q3: given (measured from the thorax, or zero);
* shoulder q4..q6: the humerus in the torso frame, ``Ry(q4) Rx(-q5) Ry(q6)``;
* elbow q7 and pronation q8: the radius frame (the forearm's long axis with the hand's lateral
  axis, since the forearm cluster follows pronation only in part) in the humerus frame read as
  Z-X-Y, ``Rz(q7) Rx(carrying) Ry(q8)``; the middle (carrying-angle) rotation has no joint and
  is left to the fit;
* wrist q9, q10: the hand in the forearm frame, ``Rz(q9) Rx(q10) Ry(twist)``; the twist is left
  to the fit.

**Continuity.** Angles are unwrapped in time (no 2 pi jumps). Below an elevation of
:data:`PLANE_CARRY_DEG` the plane of elevation is poorly defined (it is undefined with the arm
hanging, where only q4 + q6 is): there the plane is interpolated in time from the nearest frames
with a larger elevation (held at the ends), and the axial rotation takes the rest of the turn,
so the pair stays continuous through the singular posture. Frames whose segment is not measured
get angles interpolated in time from the measured ones.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.conventions import (
    humerus_rotation_matrix,
    shoulder_angles,
    torso_rotation_matrix,
)
from rhubm_qp.body.conventions import zxy_angles as _zxy_angles

from .frames import frame_from_y_and_z
from .targets import FitTargets

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Elevation [deg] below which the plane of elevation is carried over from other frames.
PLANE_CARRY_DEG = 15.0


def fill_invalid(values: Array, valid: BoolArray) -> Array:
    """Linear interpolation in time of the rows where ``valid`` is False (ends held).

    Rows are frames; with no valid row the result is zeros.
    """
    out = np.array(values, dtype=float)
    ok = np.asarray(valid, dtype=bool)
    if ok.all():
        return out
    if not ok.any():
        return np.zeros_like(out)
    t = np.arange(out.shape[0], dtype=float)
    flat = out.reshape(out.shape[0], -1)
    for j in range(flat.shape[1]):
        flat[~ok, j] = np.interp(t[~ok], t[ok], flat[ok, j])
    return flat.reshape(out.shape)


def fill_unwrapped(values: Array, valid: BoolArray) -> Array:
    """Angles unwrapped in time over the valid rows, then interpolated over the others.

    ``values`` is (N,) or (N, K) [rad]; with no valid row the result is zeros.
    """
    vals = np.asarray(values, dtype=float)
    ok = np.asarray(valid, dtype=bool)
    if not ok.any():
        return np.zeros_like(vals)
    idx = np.flatnonzero(ok)
    unwrapped = np.unwrap(vals[idx], axis=0)
    t = np.arange(vals.shape[0], dtype=float)
    if vals.ndim == 1:
        return np.interp(t, idx.astype(float), unwrapped)
    return np.column_stack(
        [np.interp(t, idx.astype(float), unwrapped[:, j]) for j in range(vals.shape[1])]
    )


def unwrap_columns(q: Array, centre: Array | None = None) -> Array:
    """Unwrap each column in time; then shift it by a multiple of 2 pi so that its median
    lies within pi of ``centre`` (default 0)."""
    out = np.unwrap(np.asarray(q, dtype=float), axis=0)
    c = np.zeros(out.shape[1]) if centre is None else np.asarray(centre, dtype=float)
    med = np.median(out, axis=0)
    out -= 2.0 * np.pi * np.round((med - c) / (2.0 * np.pi))
    return out


def _valid_rot(rot: Array) -> BoolArray:
    return np.all(np.isfinite(rot), axis=(1, 2))


def initial_angles(targets: FitTargets) -> tuple[Array, BoolArray]:
    """Start angles (N, 10) [rad] and a mask of the frames where every segment was measured."""
    n = targets.n_frames
    q = np.zeros((n, 10))
    q[:, :3] = np.nan_to_num(targets.torso)
    hum = targets.rotations["humerus"]
    fore = targets.rotations["forearm"]
    hand = targets.rotations["hand"]
    ok_h = _valid_rot(hum)
    ok_f = _valid_rot(fore) & ok_h
    ok_w = _valid_rot(hand) & _valid_rot(fore)
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    hum0 = np.where(ok_h[:, None, None], hum, eye)
    fore0 = np.where(_valid_rot(fore)[:, None, None], fore, eye)
    hand0 = np.where(_valid_rot(hand)[:, None, None], hand, eye)
    # Radius frame for the start: the forearm's long axis with the hand's lateral axis (the
    # hand turns with the radius; the forearm cluster follows pronation only in part).
    radius = frame_from_y_and_z(fore0[:, :, 1], hand0[:, :, 2])
    fore0 = np.where(
        ok_w[:, None, None] & np.all(np.isfinite(radius), axis=(1, 2))[:, None, None], radius, fore0
    )

    rel = torso_rotation_matrix(q).transpose(0, 2, 1) @ hum0
    plane, elev, axial = shoulder_angles(rel)
    well = ok_h & (elev > np.deg2rad(PLANE_CARRY_DEG))
    if well.any() and not well.all():
        # The plane through its unwrapped well-defined values, interpolated in time.
        carried_plane = fill_unwrapped(plane, well)
        sub = np.zeros((n, 10))
        sub[:, 3] = carried_plane
        # The rotation left after the carried plane, read as Ry(p2) Rx(-q5) Ry(q6): near the
        # singularity p2 is a turn about the (nearly) shared vertical axis, given to q6.
        rest = humerus_rotation_matrix(sub).transpose(0, 2, 1) @ rel
        p2, e2, a2 = shoulder_angles(rest)
        carried = ~well
        plane = np.where(carried, carried_plane, plane)
        elev = np.where(carried, e2, elev)
        axial = np.where(carried, a2 + p2, axial)
    q[:, 3], q[:, 4], q[:, 5] = plane, elev, axial

    flex, _, pron = _zxy_angles(hum0.transpose(0, 2, 1) @ fore0)
    q[:, 6], q[:, 7] = flex, pron
    wflex, wdev, _ = _zxy_angles(fore0.transpose(0, 2, 1) @ hand0)
    q[:, 8], q[:, 9] = wflex, wdev

    for cols, ok in (((3, 4, 5), ok_h), ((6, 7), ok_f), ((8, 9), ok_w)):
        c = list(cols)
        q[:, c] = fill_unwrapped(q[:, c], ok)
    q = unwrap_columns(q)
    return q, ok_h & ok_f & ok_w
